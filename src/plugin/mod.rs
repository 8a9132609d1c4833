//! Finding, loading and checking plugins, and calling them safely.
//!
//! Libraries are loaded once and never unloaded (`dlclose` with live
//! thread-local destructors can crash), so every table pointer handed out
//! stays valid for the life of the process.

pub mod params;

use snell_plugin::abi::{
    self, BrdfBatchTable, BrdfTable, BrdfTableGltf, ENTRY_SYMBOL, EntryFn, ErrorSink,
    GltfMaterialC, IntegratorTable, IntegratorTableBatch, KIND_BRDF, KIND_INTEGRATOR,
    MaterialParams, PluginHeader, STATUS_OK, StrRef,
};
use snell_plugin::brdf::BrdfBatchHandle;
use std::collections::HashMap;
use std::ffi::c_void;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

pub use params::OwnedParams;

/// What a plugin provides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// a material model
    Brdf,
    /// a light-transport algorithm
    Integrator,
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(match self {
            Kind::Brdf => "brdf",
            Kind::Integrator => "integrator",
        })
    }
}

/// A plugin could not be found, loaded or used.
#[derive(Debug, thiserror::Error)]
pub enum PluginError {
    /// no library of that name on the search path
    #[error("no {kind} plugin named `{name}`{suggestion} (looked for {file} in: {})", dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", "))]
    NotFound {
        /// `; did you mean …?` from the libraries on the path, or empty
        suggestion: String,
        /// wanted kind
        kind: Kind,
        /// wanted name
        name: String,
        /// file name searched for
        file: String,
        /// directories searched
        dirs: Vec<PathBuf>,
    },
    /// an explicit path outside the search path, without permission
    #[error("{}: loading a plugin from an explicit path runs its code; pass --allow-plugin-path to allow it, or put it in a plugin directory", .0.display())]
    PathNotAllowed(PathBuf),
    /// the dynamic loader refused the file
    #[error("{}: cannot load library: {msg}", path.display())]
    Load {
        /// library
        path: PathBuf,
        /// loader's message
        msg: String,
    },
    /// the library is not a snell plugin or speaks another ABI
    #[error("{}: {msg}", path.display())]
    Incompatible {
        /// library
        path: PathBuf,
        /// what is wrong
        msg: String,
    },
    /// the plugin rejected its parameters or failed
    #[error("{kind} plugin `{name}`: {msg}")]
    Failed {
        /// kind
        kind: Kind,
        /// name
        name: String,
        /// its message
        msg: String,
    },
}

/// A loaded plugin library: its header fields and table.
#[derive(Clone, Debug)]
pub struct Plugin {
    /// kind
    pub kind: Kind,
    /// name from the header
    pub name: String,
    /// the plugin's version string
    pub version: String,
    /// one-line description
    pub description: String,
    /// ABI version the plugin was built for
    pub abi: (u32, u32),
    /// file it came from
    pub path: PathBuf,
    table: *const c_void,
    /// bytes of the table, as the header gives them
    table_size: usize,
    /// (v1.6) a BRDF plugin's own batch entries, if it has them
    batch: *const BrdfBatchTable,
}

// SAFETY: the table and the batch entries are immutable static data inside
// a library that is never unloaded.
unsafe impl Send for Plugin {}
// SAFETY: as above.
unsafe impl Sync for Plugin {}

/// File name of plugin `name`: `libsnell_<name>.so` (with the platform's affixes).
pub fn file_name(name: &str) -> String {
    format!(
        "{}snell_{}{}",
        std::env::consts::DLL_PREFIX,
        name.replace('-', "_"),
        std::env::consts::DLL_SUFFIX
    )
}

/// The directories searched, in order: the pipeline's `plugin_dirs`, each
/// entry of `$SNELL_PLUGIN_PATH`, the plugins built with this snell, then
/// the executable's `plugins/` and its own directory. What the user names
/// comes first; the plugins built with this very host come before whatever
/// else sits next to the executable (a cargo target directory also holds
/// plugin copies from earlier workspace builds).
pub fn search_dirs(extra: &[PathBuf]) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = extra.to_vec();
    if let Some(p) = std::env::var_os("SNELL_PLUGIN_PATH") {
        dirs.extend(std::env::split_paths(&p).filter(|d| !d.as_os_str().is_empty()));
    }
    dirs.extend(builtin_dir());
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        dirs.push(exe_dir.join("plugins"));
        dirs.push(exe_dir);
    }
    dirs
}

/// The shipped plugins, carried inside the binary (written by `build.rs`).
mod embedded {
    include!(concat!(env!("OUT_DIR"), "/embedded_plugins.rs"));
}

/// Where the shipped plugins are: the build tree's directory while it
/// exists (`cargo run`, the tests), else the copies this binary carries,
/// written once into `$SNELL_CACHE_DIR`, `$XDG_CACHE_HOME/snell` or
/// `~/.cache/snell` (an installed or copied snell). `SNELL_IGNORE_BUILD_DIR`
/// set makes it act as if the build tree were gone.
fn builtin_dir() -> Option<PathBuf> {
    let baked = PathBuf::from(env!("SNELL_BUILTIN_PLUGIN_DIR"));
    if baked.is_dir() && std::env::var_os("SNELL_IGNORE_BUILD_DIR").is_none() {
        return Some(baked);
    }
    static EXTRACTED: OnceLock<Option<PathBuf>> = OnceLock::new();
    EXTRACTED
        .get_or_init(|| {
            let root = std::env::var_os("SNELL_CACHE_DIR")
                .map(PathBuf::from)
                .or_else(|| {
                    std::env::var_os("XDG_CACHE_HOME").map(|d| PathBuf::from(d).join("snell"))
                })
                .or_else(|| std::env::var_os("HOME").map(|d| PathBuf::from(d).join(".cache/snell")))
                .unwrap_or_else(|| std::env::temp_dir().join("snell"));
            extract_embedded(&root).ok()
        })
        .clone()
}

/// Writes the embedded plugins into a directory of `root` named by this
/// version and the plugins' hash (so two snell builds never share one), each
/// file through a temporary name and a rename, and a `.complete` marker last.
fn extract_embedded(root: &Path) -> std::io::Result<PathBuf> {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    for (name, bytes) in embedded::PLUGINS {
        h.update(name.as_bytes());
        h.update(bytes);
    }
    let dir = root.join(format!(
        "plugins-{}-{:016x}",
        env!("CARGO_PKG_VERSION"),
        h.digest()
    ));
    if dir.join(".complete").is_file() {
        return Ok(dir);
    }
    std::fs::create_dir_all(&dir)?;
    for (name, bytes) in embedded::PLUGINS {
        let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
        std::fs::write(&tmp, bytes)?;
        std::fs::rename(&tmp, dir.join(name))?;
    }
    std::fs::write(dir.join(".complete"), b"")?;
    Ok(dir)
}

/// The plugin libraries in `dir` (files named `libsnell_NAME.so`), sorted,
/// each with the plugin name its file is named for.
fn library_files(dir: &Path) -> Vec<(PathBuf, String)> {
    let (prefix, suffix) = (
        format!("{}snell_", std::env::consts::DLL_PREFIX),
        std::env::consts::DLL_SUFFIX,
    );
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<(PathBuf, String)> = entries
        .filter_map(|e| {
            let path = e.ok()?.path();
            let name = path.file_name()?.to_str()?;
            let name = name
                .strip_prefix(&prefix)?
                .strip_suffix(suffix)?
                .replace('_', "-");
            Some((path, name))
        })
        .collect();
    files.sort();
    files
}

/// Plugin names the libraries in `dirs` are named for.
fn installed_names(dirs: &[PathBuf]) -> Vec<String> {
    dirs.iter()
        .flat_map(|d| library_files(d))
        .map(|(_, name)| name)
        .collect()
}

/// Finds plugin `spec` of `kind`: a name looked up in `dirs`, or a path to a
/// library, which must lie in one of `dirs` unless `allow_path` is set.
pub fn find(
    spec: &str,
    kind: Kind,
    dirs: &[PathBuf],
    allow_path: bool,
) -> Result<Plugin, PluginError> {
    let is_path = spec.contains('/')
        || spec.contains(std::path::MAIN_SEPARATOR)
        || spec.ends_with(std::env::consts::DLL_SUFFIX);
    let plugin = if is_path {
        let path = PathBuf::from(spec);
        let inside = path
            .canonicalize()
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .is_some_and(|parent| {
                dirs.iter()
                    .any(|d| d.canonicalize().ok().as_deref() == Some(&parent))
            });
        if !allow_path && !inside {
            return Err(PluginError::PathNotAllowed(path));
        }
        load(&path)?
    } else {
        let file = file_name(spec);
        let Some(path) = dirs.iter().map(|d| d.join(&file)).find(|p| p.is_file()) else {
            return Err(PluginError::NotFound {
                suggestion: crate::report::did_you_mean(
                    spec,
                    installed_names(dirs).iter().map(String::as_str),
                ),
                kind,
                name: spec.to_string(),
                file,
                dirs: dirs.to_vec(),
            });
        };
        let p = load(&path)?;
        if p.name != spec.replace('_', "-") && p.name != spec {
            return Err(PluginError::Incompatible {
                path,
                msg: format!(
                    "file is named for `{spec}` but the plugin calls itself `{}`",
                    p.name
                ),
            });
        }
        p
    };
    if plugin.kind != kind {
        return Err(PluginError::Incompatible {
            path: plugin.path,
            msg: format!(
                "`{}` is a {} plugin, not a {kind} plugin",
                plugin.name, plugin.kind
            ),
        });
    }
    Ok(plugin)
}

/// Every plugin library in `dirs` (first of each file name wins), with load errors.
pub fn discover(dirs: &[PathBuf]) -> Vec<Result<Plugin, PluginError>> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for d in dirs {
        for (f, _) in library_files(d) {
            if seen.insert(f.file_name().map(|n| n.to_os_string())) {
                out.push(load(&f));
            }
        }
    }
    out
}

fn libraries() -> &'static Mutex<HashMap<PathBuf, Plugin>> {
    static LIBS: OnceLock<Mutex<HashMap<PathBuf, Plugin>>> = OnceLock::new();
    LIBS.get_or_init(Default::default)
}

/// Loads a library and checks its header (cached by canonical path).
pub fn load(path: &Path) -> Result<Plugin, PluginError> {
    let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    let mut libs = libraries().lock().unwrap_or_else(|e| e.into_inner());
    if let Some(p) = libs.get(&key) {
        return Ok(p.clone());
    }
    let incompatible = |msg: String| PluginError::Incompatible {
        path: path.to_path_buf(),
        msg,
    };
    // SAFETY: loading a library runs its initialisers; that is why plugins
    // come only from the search path or an explicitly allowed path.
    let lib = unsafe { libloading::Library::new(&key) }.map_err(|e| PluginError::Load {
        path: path.to_path_buf(),
        // libloading's own words are "dlopen failed"; the loader's reason
        // (not an ELF file, a missing dependency) is the error's source.
        msg: match std::error::Error::source(&e) {
            Some(why) => format!("{e}: {why}"),
            None => e.to_string(),
        },
    })?;
    // Never unloaded: see the module docs.
    let lib: &'static libloading::Library = Box::leak(Box::new(lib));
    // SAFETY: the symbol's type is fixed by the ABI.
    let entry: libloading::Symbol<EntryFn> = unsafe { lib.get(ENTRY_SYMBOL) }.map_err(|_| {
        incompatible("not a snell plugin: no `snell_plugin_entry_v1` symbol".to_string())
    })?;
    // SAFETY: the entry function takes nothing and returns a static header.
    let header = unsafe { entry() };
    if header.is_null() {
        return Err(incompatible("the plugin's entry returned no header".into()));
    }
    // SAFETY: non-null; the first fields are fixed across all ABI versions.
    let (magic, major, minor) =
        unsafe { ((*header).magic, (*header).abi_major, (*header).abi_minor) };
    if magic != abi::MAGIC {
        return Err(incompatible("not a snell plugin (bad magic number)".into()));
    }
    if major != abi::ABI_MAJOR {
        return Err(incompatible(format!(
            "built for plugin ABI v{major}.{minor}, but this snell speaks ABI v{}.{}; rebuild the plugin against snell-plugin {}",
            abi::ABI_MAJOR,
            abi::ABI_MINOR,
            abi::ABI_MAJOR
        )));
    }
    // A newer minor version may call host functions this host lacks.
    if minor > abi::ABI_MINOR {
        return Err(incompatible(format!(
            "built for plugin ABI v{major}.{minor}, newer than this snell's v{}.{}; update snell or rebuild the plugin against an older snell-plugin",
            abi::ABI_MAJOR,
            abi::ABI_MINOR
        )));
    }
    // The header is read field by field through the raw pointer, never as a
    // `&PluginHeader`: an older plugin's static header is shorter than ours.
    let size = match minor {
        6.. => std::mem::size_of::<PluginHeader>(),
        5 => std::mem::offset_of!(PluginHeader, batch),
        _ => std::mem::offset_of!(PluginHeader, contract),
    };
    // SAFETY: same major version, so the fields before `contract` are laid
    // out as ours; `header_size` is one of them.
    let header_size = unsafe { (*header).header_size } as usize;
    if header_size < size {
        return Err(incompatible(format!(
            "header is {header_size} bytes, expected {size}"
        )));
    }
    // SAFETY: the header holds `size` bytes (checked above).
    let (kind, name, version, description, table_size, table) = unsafe {
        let h = header;
        (
            (*h).kind,
            (*h).name,
            (*h).version,
            (*h).description,
            (*h).table_size,
            (*h).table,
        )
    };
    // Before v1.5 a header ends before `contract`: those plugins were built to contract 1.
    // SAFETY: read only where the header is long enough to hold it (v1.5, checked above).
    let contract = if minor >= 5 {
        unsafe { (*header).contract }
    } else {
        1
    };
    if contract != abi::CONTRACT {
        return Err(incompatible(format!(
            "built to sampler and ray-offset contract {contract}, but this snell's is {}: its random numbers or shadow-ray origins would differ from the host's; rebuild the plugin against this snell's snell-plugin",
            abi::CONTRACT
        )));
    }
    // SAFETY: read only where the header holds it (v1.6, checked above).
    let batch = if minor >= 6 && kind == KIND_BRDF {
        unsafe { (*header).batch as *const BrdfBatchTable }
    } else {
        std::ptr::null()
    };
    let kind = match kind {
        KIND_BRDF => Kind::Brdf,
        KIND_INTEGRATOR => Kind::Integrator,
        k => return Err(incompatible(format!("unknown plugin kind {k}"))),
    };
    let want = match kind {
        Kind::Brdf => std::mem::size_of::<BrdfTable>(),
        Kind::Integrator => std::mem::size_of::<IntegratorTable>(),
    };
    if table.is_null() || (table_size as usize) < want {
        return Err(incompatible(format!(
            "function table is {table_size} bytes, expected {want}"
        )));
    }
    // SAFETY: the strings are static in the library, which stays loaded;
    // they are checked, not trusted, to be UTF-8 (a C or Zig plugin may
    // hand over any bytes).
    let s = |r: StrRef, what: &str| {
        std::str::from_utf8(unsafe { r.as_bytes() })
            .map(str::to_string)
            .map_err(|e| incompatible(format!("its {what} is not UTF-8 ({e})")))
    };
    let plugin = Plugin {
        kind,
        name: s(name, "name")?,
        version: s(version, "version")?,
        description: s(description, "description")?,
        abi: (major, minor),
        path: path.to_path_buf(),
        table,
        table_size: table_size as usize,
        batch,
    };
    libs.insert(key, plugin.clone());
    Ok(plugin)
}

/// Collects messages a plugin writes to an [`ErrorSink`].
#[derive(Default)]
pub struct Messages(pub String);

extern "C" fn sink_write(ctx: *mut c_void, msg: StrRef) {
    // SAFETY: ctx is the `Messages` that made the sink, alive for the call;
    // the message is valid for the call.
    let (m, s) = unsafe { (&mut *(ctx as *mut Messages), msg.as_bytes()) };
    if !m.0.is_empty() {
        m.0.push_str("; ");
    }
    m.0.push_str(&String::from_utf8_lossy(s));
}

impl Messages {
    /// A sink writing into `self`.
    pub fn sink(&mut self) -> ErrorSink {
        ErrorSink {
            ctx: self as *mut Messages as *mut c_void,
            write: sink_write,
        }
    }
}

impl Plugin {
    fn failed(&self, msg: String) -> PluginError {
        PluginError::Failed {
            kind: self.kind,
            name: self.name.clone(),
            msg,
        }
    }

    /// The BRDF table (only for `Kind::Brdf`).
    pub fn brdf_table(&self) -> &'static BrdfTable {
        assert_eq!(self.kind, Kind::Brdf);
        // SAFETY: checked kind and size at load; static in a never-unloaded library.
        unsafe { &*(self.table as *const BrdfTable) }
    }

    /// The integrator table (only for `Kind::Integrator`).
    pub fn integrator_table(&self) -> &'static IntegratorTable {
        assert_eq!(self.kind, Kind::Integrator);
        // SAFETY: as for `brdf_table`.
        unsafe { &*(self.table as *const IntegratorTable) }
    }

    /// True if this is the shipped plugin `name`: the one built with this
    /// snell (or carried inside it), not a user's plugin of that name found
    /// first. The host's own kernels stand in only for shipped plugins,
    /// whose code they are held to.
    pub fn is_shipped(&self, name: &str) -> bool {
        self.name == name
            && self
                .path
                .parent()
                .is_some_and(|d| builtin_dir().as_deref() == Some(d))
    }

    /// Creates a BRDF instance for one material.
    pub fn create_brdf(
        &self,
        material: &MaterialParams,
        options: &OwnedParams,
    ) -> Result<BrdfInstance, PluginError> {
        let table = self.brdf_table();
        let mut msgs = Messages::default();
        let mut inst: *mut c_void = std::ptr::null_mut();
        let status = (table.create)(material, options.list(), msgs.sink(), &mut inst);
        if status != STATUS_OK || inst.is_null() {
            return Err(self.failed(if msgs.0.is_empty() {
                format!("create failed (status {status})")
            } else {
                msgs.0
            }));
        }
        let lobes = (table.lobes)(inst);
        Ok(BrdfInstance { table, inst, lobes })
    }

    /// The batch entries of a BRDF plugin (ABI v1.6): its own, or for an
    /// older plugin the adapter that loops over its scalar entries.
    pub fn brdf_batch(&self) -> BrdfBatchHandle {
        BrdfBatchHandle {
            table: self.brdf_table(),
            batch: if self.batch.is_null() {
                &snell_plugin::brdf::ADAPTER
            } else {
                self.batch
            },
        }
    }

    /// True if the plugin has batch entries of its own (ABI v1.6), rather
    /// than the host's adapter over its scalar ones.
    pub fn has_own_batch(&self) -> bool {
        !self.batch.is_null()
    }

    /// The glTF part of a BRDF table (ABI v1.4), if the plugin has one.
    pub fn gltf_table(&self) -> Option<&'static BrdfTableGltf> {
        if self.kind != Kind::Brdf
            || self.abi < (1, 4)
            || self.table_size < std::mem::size_of::<BrdfTableGltf>()
        {
            return None;
        }
        // SAFETY: a v1.4 table of this size is a BrdfTableGltf (checked at load).
        Some(unsafe { &*(self.table as *const BrdfTableGltf) })
    }

    /// Creates a BRDF instance for a glTF material through the plugin's
    /// glTF entry (`None` if it has none).
    pub fn create_brdf_gltf(
        &self,
        material: &MaterialParams,
        gltf: &GltfMaterialC,
        options: &OwnedParams,
    ) -> Option<Result<BrdfInstance, PluginError>> {
        let g = self.gltf_table()?;
        let mut msgs = Messages::default();
        let mut inst: *mut c_void = std::ptr::null_mut();
        let status = (g.create_gltf)(material, gltf, options.list(), msgs.sink(), &mut inst);
        if status != STATUS_OK || inst.is_null() {
            return Some(Err(self.failed(if msgs.0.is_empty() {
                format!("create failed (status {status})")
            } else {
                msgs.0
            })));
        }
        let lobes = (g.base.lobes)(inst);
        Some(Ok(BrdfInstance {
            table: &g.base,
            inst,
            lobes,
        }))
    }

    /// Creates the integrator instance.
    pub fn create_integrator(
        &self,
        options: &OwnedParams,
    ) -> Result<IntegratorInstance, PluginError> {
        let table = self.integrator_table();
        let mut msgs = Messages::default();
        let mut inst: *mut c_void = std::ptr::null_mut();
        let status = (table.create)(options.list(), msgs.sink(), &mut inst);
        if status != STATUS_OK || inst.is_null() {
            return Err(self.failed(if msgs.0.is_empty() {
                format!("create failed (status {status})")
            } else {
                msgs.0
            }));
        }
        // v1.6 tables end in `li_n`; older ones are called a lane at a time.
        let li_n = (self.abi >= (1, 6)
            && self.table_size >= std::mem::size_of::<IntegratorTableBatch>())
        .then(|| {
            // SAFETY: a v1.6 table of this size is an IntegratorTableBatch.
            unsafe { (*(self.table as *const IntegratorTableBatch)).li_n }
        });
        // The shipped `path` reads its options as the host reads them here.
        let kernel = self.is_shipped("path").then(|| {
            // SAFETY: `options` owns the list for this call.
            let mut params = unsafe { snell_plugin::Params::from_abi(options.list()) };
            snell_transport::PathTracer::path(&mut params).ok()
        });
        Ok(IntegratorInstance {
            table,
            li_n,
            inst,
            name: self.name.clone(),
            kernel: kernel.flatten(),
        })
    }
}

/// A BRDF plugin instance, destroyed through its own library.
pub struct BrdfInstance {
    /// the plugin's table
    pub table: &'static BrdfTable,
    /// the instance
    pub inst: *mut c_void,
    /// its lobe flags
    pub lobes: u32,
}

// SAFETY: BRDF instances are immutable after create (the `Brdf` trait is Send + Sync).
unsafe impl Send for BrdfInstance {}
// SAFETY: as above.
unsafe impl Sync for BrdfInstance {}

impl Drop for BrdfInstance {
    fn drop(&mut self) {
        (self.table.destroy)(self.inst);
    }
}

/// An integrator plugin instance.
pub struct IntegratorInstance {
    /// the plugin's table
    pub table: &'static IntegratorTable,
    /// (v1.6) its batch entry, if it has one
    pub li_n: Option<abi::LiN>,
    /// the instance
    pub inst: *mut c_void,
    /// plugin name, for messages
    pub name: String,
    /// the estimator, where the host's path kernel may run in the
    /// plugin's place (the shipped `path`; `render/kernel`)
    pub kernel: Option<snell_transport::PathTracer>,
}

// SAFETY: integrator instances are immutable after create (the trait is Send + Sync).
unsafe impl Send for IntegratorInstance {}
// SAFETY: as above.
unsafe impl Sync for IntegratorInstance {}

impl Drop for IntegratorInstance {
    fn drop(&mut self) {
        (self.table.destroy)(self.inst);
    }
}
