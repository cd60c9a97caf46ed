//! Generates the filter from its spec at every build that changed it:
//! `OUT_DIR/{{filter}}.rs`, which `src/main.rs` includes. A spec error fails the build
//! with the spec's diagnostics (file, line, column).

fn main() -> Result<(), estc_build::Error> {
    estc_build::compile(&["filters/{{filter}}.est"])
}
