//! Test fixture: a library claiming plugin ABI v99, which the host must
//! refuse by naming both versions. Not shipped with snell.

use snell_plugin::abi::{self, PluginHeader, StaticHeader, StrRef};

static HEADER: StaticHeader = StaticHeader(PluginHeader {
    magic: abi::MAGIC,
    abi_major: 99,
    abi_minor: 3,
    header_size: std::mem::size_of::<PluginHeader>() as u32,
    kind: abi::KIND_BRDF,
    name: StrRef::new("test-wrong-abi"),
    version: StrRef::new("0.0.0"),
    description: StrRef::new("test fixture: built for ABI v99"),
    table_size: 0,
    table: std::ptr::null(),
    contract: abi::CONTRACT,
    batch: std::ptr::null(),
});

/// The entry point, with a header from the future.
#[unsafe(no_mangle)]
pub extern "C" fn snell_plugin_entry_v1() -> *const PluginHeader {
    &HEADER.0
}
