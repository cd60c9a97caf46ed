//! Checks spec files and prints their diagnostics: `cargo run -p estimator-spec
//! --example check -- FILE.est...` (exit status 1 if any file has errors).

fn main() {
    let mut failed = false;
    for arg in std::env::args().skip(1) {
        match estimator_spec::load_file(std::path::Path::new(&arg)) {
            Ok(e) => println!(
                "{arg}: ok: estimator `{}`, {} states, {} measurements",
                e.name,
                e.state_len(),
                e.measurements.len()
            ),
            Err(d) => {
                failed = true;
                print!("{d}");
                println!("{arg}: {} error(s)", d.len());
            }
        }
    }
    std::process::exit(i32::from(failed));
}
