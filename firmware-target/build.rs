//! Puts `memory.x` where cortex-m-rt's linker script finds it. With feature `c-filter`,
//! also prints the f32 tracking filter as C99 (`codegen::emit::c`, prefix `tracking`,
//! the looped correction with `size-first`) and compiles it with `arm-none-eabi-gcc`
//! through the `cc` crate: `-O2` for the release profile (with the `SPEED_FLAGS` that keep
//! gcc's live ranges short), `-Os` for release-size, `-ffp-contract=off -fno-math-errno
//! -ffreestanding`, warnings as errors, `c/` first
//! on the include path (its `math.h`: the toolchain ships no C library). Writes
//! `c_layout.rs` (the C struct's array lengths).
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is next to build.rs");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    #[cfg(feature = "c-filter")]
    c_filter::build(&out);
}

#[cfg(feature = "c-filter")]
mod c_filter {
    use std::fmt::Write as _;
    use std::path::Path;
    use std::{env, fs};

    use codegen::emit::{emit_c, COptions};
    use codegen::lower::program::{self, RankOneStyle};
    use codegen::lower::LoweredFilter;
    use estimator_spec::model::Precision;

    /// gcc flags of the speed-first (`-O2`) build, each measured on the IMU step under
    /// QEMU (README, "The generated C in the same firmware"): `-fno-tree-sink` (gcc would
    /// sink each row's products past its checks, away from their loads, and spill the
    /// loaded covariance entries), `-fno-tree-pre -fno-gcse -fno-schedule-insns` (the same
    /// for partial redundancy elimination and pre-allocation scheduling), and
    /// `-mtune=cortex-r5`, under which gcc selects the non-fused `vmla`/`vmls` (the
    /// multiply and the add each rounded, as LLVM does for the Rust build) that its
    /// Cortex-M4 tuning never selects. None changes a bit of the output.
    const SPEED_FLAGS: [&str; 5] = [
        "-fno-tree-sink",
        "-fno-tree-pre",
        "-fno-gcse",
        "-fno-schedule-insns",
        "-mtune=cortex-r5",
    ];

    pub fn build(out: &Path) {
        let spec_path = Path::new("../estimator-spec/specs/tracking.est");
        println!("cargo:rerun-if-changed={}", spec_path.display());
        println!("cargo:rerun-if-changed=c/math.h");
        let spec = estimator_spec::load_file(spec_path).unwrap_or_else(|d| {
            panic!("{}", d.render(false));
        });
        let lowered = LoweredFilter::new(&spec);
        let style = if env::var_os("CARGO_FEATURE_SIZE_FIRST").is_some() {
            RankOneStyle::Looped
        } else {
            RankOneStyle::DEFAULT
        };
        let ir = program::build(&lowered, style);
        let options = COptions {
            precision: Precision::F32,
            source_name: "estimator-spec/specs/tracking.est".into(),
            prefix: None,
        };
        let files = emit_c(&lowered, &ir, &options).unwrap_or_else(|e| panic!("{e}"));
        let c_dir = out.join("c");
        fs::create_dir_all(&c_dir).expect("OUT_DIR is writable");
        fs::write(c_dir.join(files.header_name()), &files.header).expect("writes");
        fs::write(c_dir.join(files.source_name()), &files.source).expect("writes");
        // The struct's size, for the firmware's layout check.
        fs::write(
            c_dir.join("layout.c"),
            "#include \"tracking.h\"\nuint32_t tracking_sizeof_filter(void) { return (uint32_t)sizeof(tracking_filter); }\n",
        )
        .expect("writes");
        let opt = match env::var("OPT_LEVEL").as_deref() {
            Ok("s" | "z") => "s",
            _ => "2",
        };
        let mut build = cc::Build::new();
        if opt == "2" {
            for flag in SPEED_FLAGS {
                build.flag(flag);
            }
        }
        build
            .compiler("arm-none-eabi-gcc")
            .archiver("arm-none-eabi-ar")
            .file(c_dir.join(files.source_name()))
            .file(c_dir.join("layout.c"))
            .include("c")
            .include(&c_dir)
            .std("c99")
            .opt_level_str(opt)
            .debug(false)
            .warnings(true)
            .extra_warnings(true)
            .warnings_into_errors(true)
            .flag("-Wpedantic")
            .flag("-ffreestanding")
            .flag("-ffp-contract=off")
            .flag("-fno-math-errno")
            .flag("-mcpu=cortex-m4")
            .flag("-mthumb")
            .flag("-mfloat-abi=hard")
            .flag("-mfpu=fpv4-sp-d16")
            .compile("tracking_c");
        let n = spec.state_len();
        let params: usize = spec.params.iter().map(|p| p.ty.len()).sum::<usize>()
            + spec
                .states
                .iter()
                .filter_map(|s| s.noise.as_ref().map(|_| s.len()))
                .sum::<usize>()
            + spec.measurements.iter().map(|m| m.ty.len() + 2).sum::<usize>();
        let mut layout = String::new();
        let _ = writeln!(layout, "/// Scalars of `tracking_params` (every field is scalars).");
        let _ = writeln!(layout, "pub const PARAM_SCALARS: usize = {params};");
        let _ = writeln!(layout, "/// Words of the state and row masks.");
        let _ = writeln!(layout, "pub const STATE_WORDS: usize = {};", n.div_ceil(64).max(1));
        let _ = writeln!(
            layout,
            "pub const ROW_WORDS: usize = {};",
            spec.row_count().div_ceil(64).max(1)
        );
        let _ = writeln!(layout, "/// `C_OPT`: the C compiler's optimisation flag.");
        let _ = writeln!(layout, "pub const C_OPT: &str = \"-O{opt}\";");
        fs::write(out.join("c_layout.rs"), layout).expect("writes");
    }
}
