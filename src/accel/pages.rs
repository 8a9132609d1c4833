//! The BVH's arrays on 2 MiB pages where the system lends them.
//!
//! Incoherent rays read nodes and primitives all over arrays of many
//! megabytes (igea's 268k triangles: 13 MB). On 4 KiB pages that is
//! thousands of pages, more than a core's TLB holds, so most node visits
//! also walk the page table; on 2 MiB pages the same arrays are a handful.
//! Where transparent huge pages run in `madvise` mode (this project's
//! machines, and many distributions' default), Linux lends them only to
//! memory marked `MADV_HUGEPAGE` before it is first touched. So the arrays
//! are written into new allocations marked first. Large allocations are
//! normally fresh mappings; where the allocator hands back memory already
//! touched, or the system has no huge pages, they stay on small pages.
//! Either way the contents are the same.

/// Arrays below this stay where they are: an allocation shorter than two
/// huge pages may not hold one aligned 2 MiB page.
const HUGE_BYTES: usize = 4 << 20;

/// An empty vector with room for `n` elements, on memory marked for huge
/// pages if it is large (on default pages where the system has none to lend).
pub(super) fn with_huge_capacity<T>(n: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    if n * size_of::<T>() >= HUGE_BYTES {
        advise_huge(v.spare_capacity_mut());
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

/// Marks the whole 4 KiB pages inside `room` for huge pages.
#[cfg(target_os = "linux")]
fn advise_huge<T>(room: &mut [std::mem::MaybeUninit<T>]) {
    const PAGE: usize = 4096;
    let start = room.as_mut_ptr() as usize;
    let lo = start.next_multiple_of(PAGE);
    let hi = (start + size_of_val(room)) & !(PAGE - 1);
    if hi > lo {
        // SAFETY: [lo, hi) lies inside `room`, memory we hold; the advice
        // changes how it is backed, never its contents. A refusal (no
        // transparent huge pages) leaves it as it was, which is fine.
        unsafe { libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE) };
    }
}

/// Elsewhere the arrays stay on the system's default pages.
#[cfg(not(target_os = "linux"))]
fn advise_huge<T>(_room: &mut [std::mem::MaybeUninit<T>]) {}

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
            let at = fresh.as_ptr();
            fresh.extend((0..n as u64).rev());
            // Filled where it was marked, not moved.
            assert_eq!(fresh.as_ptr(), at);
            assert!(fresh.iter().rev().copied().eq(0..n as u64));
        }
    }
}
