//! Finding and loading plug-in libraries.
//!
//! Search order: the directories a config lists, then `STRIDE_PLUGIN_PATH`
//! (`:`-separated), then the directory of the running executable. A library
//! `lib<name>.so` is a plug-in when it exports `stride_plugin_compat_<name>`.

use super::abi::CompatRecord;
use super::guard::panic_message;
use super::manifest::{PluginManifest, StageEntry, TaskEntry};
use std::mem::MaybeUninit;
use std::panic::catch_unwind;
use std::path::{Path, PathBuf};

/// Why a plug-in could not be used.
#[derive(Debug, thiserror::Error)]
pub enum PluginError {
    #[error("cannot load plug-in library {path}: {reason}")]
    Load { path: PathBuf, reason: String },
    #[error("{path} is not a stride plug-in (no symbol {symbol})")]
    NotAPlugin { path: PathBuf, symbol: String },
    #[error(
        "refusing plug-in {path}: it was built against another stride-core\n  plug-in: {plugin}\n  host:    {host}"
    )]
    /// The records are boxed: two of them would make every `Result` carrying this error large.
    Incompatible { path: PathBuf, plugin: Box<CompatRecord>, host: Box<CompatRecord> },
    #[error("plug-in {path} panicked while {what}: {message}")]
    Panicked { path: PathBuf, what: &'static str, message: String },
    #[error("unknown {kind} '{name}' (known: {known}); looked in: {looked_in}")]
    Unknown { kind: &'static str, name: String, known: String, looked_in: String },
}

/// A loaded, compatible plug-in library. Never unloaded.
pub struct LoadedPlugin {
    pub path: PathBuf,
    pub record: CompatRecord,
    pub manifest: PluginManifest,
}

/// Finds plug-ins and hands out their factories.
pub struct PluginLoader {
    pub search_path: Vec<PathBuf>,
    pub plugins: Vec<LoadedPlugin>,
    /// Libraries that looked like plug-ins but were refused, with why.
    pub refused: Vec<PluginError>,
}

impl PluginLoader {
    /// The search path for `extra` directories (from a config, relative to
    /// the working directory) followed by `STRIDE_PLUGIN_PATH` and the
    /// executable's directory.
    pub fn search_path(extra: &[PathBuf]) -> Vec<PathBuf> {
        let mut dirs: Vec<PathBuf> = extra.to_vec();
        if let Some(env) = std::env::var_os("STRIDE_PLUGIN_PATH") {
            dirs.extend(std::env::split_paths(&env).filter(|p| !p.as_os_str().is_empty()));
        }
        if let Some(dir) = std::env::current_exe().ok().and_then(|e| e.parent().map(Path::to_path_buf)) {
            dirs.push(dir);
        }
        let mut unique = Vec::new();
        for d in dirs {
            if !unique.contains(&d) {
                unique.push(d);
            }
        }
        unique
    }

    /// Loads every plug-in found on the search path. A library with the same
    /// file name as one found earlier on the path is skipped (first wins).
    pub fn discover(extra: &[PathBuf]) -> PluginLoader {
        let search_path = Self::search_path(extra);
        let mut loader = PluginLoader { search_path: search_path.clone(), plugins: Vec::new(), refused: Vec::new() };
        let mut seen = Vec::new();
        for dir in &search_path {
            let Ok(entries) = std::fs::read_dir(dir) else { continue };
            let mut files: Vec<PathBuf> =
                entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| plugin_name(p).is_some()).collect();
            files.sort();
            for path in files {
                let file = path.file_name().map(|f| f.to_os_string());
                if seen.contains(&file) {
                    continue;
                }
                match load(&path) {
                    Ok(Some(p)) => {
                        seen.push(file);
                        loader.plugins.push(p);
                    }
                    Ok(None) => {}
                    Err(e) => {
                        seen.push(file);
                        loader.refused.push(e);
                    }
                }
            }
        }
        loader
    }

    fn looked_in(&self) -> String {
        self.search_path.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    }

    fn unknown(&self, kind: &'static str, name: &str, known: Vec<&str>) -> PluginError {
        let refused = if self.refused.is_empty() {
            String::new()
        } else {
            format!(
                " ({} refused: {})",
                self.refused.len(),
                self.refused.iter().map(|e| e.to_string().replace('\n', " ")).collect::<Vec<_>>().join("; ")
            )
        };
        PluginError::Unknown {
            kind,
            name: name.to_string(),
            known: if known.is_empty() { "none".into() } else { known.join(", ") },
            looked_in: format!("{}{refused}", self.looked_in()),
        }
    }
}

impl PluginRegistry for PluginLoader {
    fn stage(&self, name: &str) -> Result<StageEntry, PluginError> {
        let found = self.plugins.iter().find_map(|p| p.manifest.stages.iter().find(|s| s.name == name));
        found.copied().ok_or_else(|| {
            let known = self.plugins.iter().flat_map(|p| p.manifest.stages.iter().map(|s| s.name)).collect();
            self.unknown("stage plug-in", name, known)
        })
    }

    fn task(&self, name: &str) -> Result<TaskEntry, PluginError> {
        let found = self.plugins.iter().find_map(|p| p.manifest.tasks.iter().find(|t| t.name == name));
        found.copied().ok_or_else(|| {
            let known = self.plugins.iter().flat_map(|p| p.manifest.tasks.iter().map(|t| t.name)).collect();
            self.unknown("task kind", name, known)
        })
    }
}

/// Where stages and task kinds come from: plug-in libraries found at run
/// time ([`PluginLoader`]) or, for tests and static builds, plug-in crates
/// linked into the binary ([`StaticRegistry`]).
pub trait PluginRegistry {
    fn stage(&self, name: &str) -> Result<StageEntry, PluginError>;
    fn task(&self, name: &str) -> Result<TaskEntry, PluginError>;
}

/// Plug-ins linked statically (their crates as ordinary dependencies).
#[derive(Default)]
pub struct StaticRegistry {
    pub stages: Vec<StageEntry>,
    pub tasks: Vec<TaskEntry>,
}

impl PluginRegistry for StaticRegistry {
    fn stage(&self, name: &str) -> Result<StageEntry, PluginError> {
        self.stages.iter().find(|s| s.name == name).copied().ok_or_else(|| PluginError::Unknown {
            kind: "stage plug-in",
            name: name.into(),
            known: self.stages.iter().map(|s| s.name).collect::<Vec<_>>().join(", "),
            looked_in: "the statically linked plug-ins".into(),
        })
    }

    fn task(&self, name: &str) -> Result<TaskEntry, PluginError> {
        self.tasks.iter().find(|t| t.name == name).copied().ok_or_else(|| PluginError::Unknown {
            kind: "task kind",
            name: name.into(),
            known: self.tasks.iter().map(|t| t.name).collect::<Vec<_>>().join(", "),
            looked_in: "the statically linked plug-ins".into(),
        })
    }
}

/// `lib<name>.so` → `name` (platform prefix and suffix).
fn plugin_name(path: &Path) -> Option<String> {
    let file = path.file_name()?.to_str()?;
    let stem = file.strip_prefix(std::env::consts::DLL_PREFIX)?.strip_suffix(std::env::consts::DLL_SUFFIX)?;
    (!stem.is_empty()).then(|| stem.to_string())
}

/// Loads one library: `Ok(None)` when it is not a plug-in at all.
fn load(path: &Path) -> Result<Option<LoadedPlugin>, PluginError> {
    match load_plugin(path) {
        Err(PluginError::NotAPlugin { .. }) => Ok(None),
        other => other.map(Some),
    }
}

/// Loads `path` as a plug-in: reads its compatibility record first, refuses
/// any mismatch, then reads its manifest.
pub fn load_plugin(path: &Path) -> Result<LoadedPlugin, PluginError> {
    let name = plugin_name(path)
        .ok_or_else(|| PluginError::Load { path: path.into(), reason: "not a dynamic library name".into() })?;
    // SAFETY: loading runs the library's initialisers; plug-ins are trusted code
    // the user asked for. The library is leaked: it is never unloaded, so
    // every `&'static` and fn pointer it hands out stays valid.
    let lib: &'static libloading::Library = unsafe {
        let lib = libloading::Library::new(path)
            .map_err(|e| PluginError::Load { path: path.into(), reason: e.to_string() })?;
        Box::leak(Box::new(lib))
    };
    let compat_symbol = format!("stride_plugin_compat_{name}");
    // SAFETY: the symbol is declared by `export_plugin!` as
    // `extern "C" fn() -> CompatRecord`, a #[repr(C)] value type. It is
    // received as `MaybeUninit<CompatRecord>` (same size, alignment and ABI):
    // a plug-in of an older ABI version writes a shorter record.
    let compat: libloading::Symbol<extern "C" fn() -> MaybeUninit<CompatRecord>> =
        unsafe { lib.get(compat_symbol.as_bytes()) }
            .map_err(|_| PluginError::NotAPlugin { path: path.into(), symbol: compat_symbol.clone() })?;
    let raw = catch_unwind(|| compat()).map_err(|p| PluginError::Panicked {
        path: path.into(),
        what: "reporting its record",
        message: panic_message(&*p),
    })?;
    // SAFETY: returned by a plug-in's compat function.
    let record = unsafe { CompatRecord::from_plugin(raw) };
    let host = CompatRecord::current();
    if record != host {
        return Err(PluginError::Incompatible { path: path.into(), plugin: Box::new(record), host: Box::new(host) });
    }
    let manifest_symbol = format!("stride_plugin_manifest_{name}");
    // SAFETY: same compiler, same stride-core (the records match), so the
    // Rust-ABI signature declared by `export_plugin!` is the one we name.
    let manifest: libloading::Symbol<fn() -> PluginManifest> = unsafe { lib.get(manifest_symbol.as_bytes()) }
        .map_err(|_| PluginError::NotAPlugin { path: path.into(), symbol: manifest_symbol })?;
    let manifest = catch_unwind(*manifest).map_err(|p| PluginError::Panicked {
        path: path.into(),
        what: "listing its stages",
        message: panic_message(&*p),
    })?;
    Ok(LoadedPlugin { path: path.into(), record, manifest })
}
