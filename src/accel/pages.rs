//! The BVH's arrays on 2 MiB pages where the system lends them.
//!
//! Incoherent rays read nodes and primitives all over arrays of many
//! megabytes (igea's 268k triangles: 13 MB). On 4 KiB pages that is
//! thousands of pages, more than a core's TLB holds, so most node visits
//! also walk the page table; on 2 MiB pages the same arrays are a handful.
//! Linux lends huge pages to memory marked `MADV_HUGEPAGE` before it is
//! first touched (the default `madvise` mode of transparent huge pages), so
//! the arrays are written into fresh, marked allocations.

/// Arrays below this stay where they are: they span few pages anyway.
const HUGE_BYTES: usize = 2 << 20;

/// An empty vector with room for `n` elements, on memory marked for huge
/// pages if it is large (on default pages where the system has none to lend).
pub(super) fn with_huge_capacity<T>(n: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    let bytes = n * size_of::<T>();
    if bytes >= HUGE_BYTES {
        advise_huge(v.as_mut_ptr() as usize, bytes);
    }
    v
}

/// `v`'s elements in a vector from [`with_huge_capacity`] (`v` itself if it
/// is small).
pub(super) fn on_huge_pages<T: Copy>(v: Vec<T>) -> Vec<T> {
    if size_of_val(v.as_slice()) < HUGE_BYTES {
        return v;
    }
    let mut fresh = with_huge_capacity(v.len());
    fresh.extend_from_slice(&v);
    fresh
}

/// Marks the whole pages of `[start, start + bytes)` for huge pages.
#[cfg(target_os = "linux")]
fn advise_huge(start: usize, bytes: usize) {
    const PAGE: usize = 4096;
    let lo = start.next_multiple_of(PAGE);
    let hi = (start + bytes) & !(PAGE - 1);
    if hi > lo {
        // SAFETY: the range lies inside one live allocation of ours; the
        // advice changes how it is backed, never its contents. A refusal
        // (no transparent huge pages) leaves it as it was, which is fine.
        unsafe { libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE) };
    }
}

/// Elsewhere the arrays stay on the system's default pages.
#[cfg(not(target_os = "linux"))]
fn advise_huge(_start: usize, _bytes: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    /// Large and small arrays come back with every element in place.
    #[test]
    fn arrays_keep_their_elements() {
        for n in [0usize, 3, 1 << 20, (3 << 20) + 17] {
            let v: Vec<u32> = (0..n as u32)
                .map(|i| i.wrapping_mul(2_654_435_761))
                .collect();
            let moved = on_huge_pages(v.clone());
            assert_eq!(moved, v, "{n} elements");
            let mut fresh = with_huge_capacity::<u64>(n);
            assert!(fresh.capacity() >= n && fresh.is_empty());
            fresh.extend((0..n as u64).rev());
            assert!(fresh.iter().rev().copied().eq(0..n as u64));
        }
    }
}
