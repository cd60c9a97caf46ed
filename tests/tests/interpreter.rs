//! The IR interpreter against the compiled module of the same spec and precision, for
//! every shipped spec in f64 and f32: 0 ULP, on the equivalence tests' configurations
//! (every function from each) and over a random sequence of 1,000 calls
//! (`estimator_tests::harness::lockstep`: predictions, scalar rows and vector updates
//! with realistic measurements, some rows switched off, some states inhibited, non-finite
//! measurements, tight gates — after every call the results, the state and the packed
//! covariance must be the same bits). `safeguards`: the generated covariance
//! safeguards, scenario by scenario, on both and on the dense reference.

mod safeguards;

use codegen::interp::Interpreter;
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;
use estimator_core::Scalar;
use estimator_tests::harness::lockstep::{equivalence_cases, lockstep};

fn spec_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../estimator-spec/specs")
        .join(format!("{name}.est"))
}

/// The interpreter of a shipped spec, lowered as `generated`'s build script lowers it.
fn interpreter<S: Scalar>(name: &str) -> Interpreter<S> {
    let spec = estimator_spec::load_file(&spec_path(name)).expect("shipped spec");
    let lf = LoweredFilter::new(&spec);
    let style = if generated::RANK_ONE_LOOPED {
        RankOneStyle::Looped
    } else {
        RankOneStyle::DEFAULT
    };
    Interpreter::new(&lf, &program::build(&lf, style))
}

macro_rules! lockstep_test {
    ($name:ident) => {
        #[test]
        fn $name() {
            let name = stringify!($name);
            let (c64, c32) = (
                generated::f64::$name::Filter::new(),
                generated::f32::$name::Filter::new(),
            );
            lockstep(c64, interpreter::<f64>(name), name, 1);
            lockstep(c32, interpreter::<f32>(name), name, 2);
            equivalence_cases(&c64, &interpreter::<f64>(name), name);
            equivalence_cases(&c32, &interpreter::<f32>(name), name);
        }
    };
}

generated::for_each_filter!(lockstep_test);
