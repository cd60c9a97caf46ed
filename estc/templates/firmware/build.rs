//! Generates the filter in f32 (the Cortex-M4F's FPU) from its spec at every build that
//! changed it: `OUT_DIR/{{filter}}.rs`, which `src/main.rs` includes; a spec error fails
//! the build with the spec's diagnostics. Also puts `memory.x` where cortex-m-rt's linker
//! script finds it.

use std::error::Error;
use std::path::PathBuf;
use std::{env, fs};

fn main() -> Result<(), Box<dyn Error>> {
    estc_build::Config::new()
        .precision(estc_build::Precision::F32)
        .compile(&["filters/{{filter}}.est"])?;

    let out = PathBuf::from(env::var_os("OUT_DIR").ok_or("cargo sets OUT_DIR")?);
    fs::copy("memory.x", out.join("memory.x"))?;
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    Ok(())
}
