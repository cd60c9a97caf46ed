//! `estc`: the estimator compiler's command line.

fn main() {
    eprintln!("estc: not yet implemented");
    std::process::exit(2);
}
