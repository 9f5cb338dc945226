//! `stride plugins`: the plug-ins found on the search path.

use crate::Failure;
use std::path::PathBuf;
use stride_core::plugin::PluginLoader;

pub fn run(extra: &[PathBuf]) -> Result<(), Failure> {
    let loader = PluginLoader::discover(extra);
    println!(
        "search path: {}",
        loader.search_path.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(":")
    );
    for p in &loader.plugins {
        println!("{} {} ({})", p.manifest.crate_name, p.manifest.version, p.path.display());
        println!("  built with {}", p.record);
        for s in &p.manifest.stages {
            println!("  stage {:<24} kind {:<16} {}", s.name, s.kind.as_str(), s.claims);
        }
        for t in &p.manifest.tasks {
            println!("  task  {:<24} reads {}", t.name, t.reads);
        }
    }
    for e in &loader.refused {
        println!("refused: {e}");
    }
    if loader.plugins.is_empty() {
        println!("no plug-ins found");
    }
    Ok(())
}
