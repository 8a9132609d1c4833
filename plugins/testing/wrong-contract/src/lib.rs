//! Test fixture: a library of this ABI version built to another sampler and
//! ray-offset contract, which the host must refuse by naming both. Not
//! shipped with snell.

use snell_plugin::abi::{self, PluginHeader, StaticHeader, StrRef};

static HEADER: StaticHeader = StaticHeader(PluginHeader {
    magic: abi::MAGIC,
    abi_major: abi::ABI_MAJOR,
    abi_minor: abi::ABI_MINOR,
    header_size: std::mem::size_of::<PluginHeader>() as u32,
    kind: abi::KIND_BRDF,
    name: StrRef::new("test-wrong-contract"),
    version: StrRef::new("0.0.0"),
    description: StrRef::new("test fixture: built to contract 99"),
    table_size: 0,
    table: std::ptr::null(),
    contract: 99,
    batch: std::ptr::null(),
});

/// The entry point, with a header of another contract.
#[unsafe(no_mangle)]
pub extern "C" fn snell_plugin_entry_v1() -> *const PluginHeader {
    &HEADER.0
}
