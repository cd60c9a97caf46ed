// Tokens passed through another macro: the call's text is not the spec, so the tokens
// are; errors still point at them.

macro_rules! my_filter {
    ($($spec:tt)*) => {
        estimator_macros::estimator! { $($spec)* }
    };
}

my_filter! {
    estimator wrapped;
    period dt = 0.1;
    state x: scalar;
    measurement m: scalar { model = y; variance = 1; }
}

fn main() {}
