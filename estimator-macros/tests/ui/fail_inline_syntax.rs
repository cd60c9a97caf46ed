// Syntax: a missing `;` and an unknown item; the other items are still checked.

estimator_macros::estimator! {
    estimator syntax
    period dt = 0.1;
    stat x: scalar;
    state y: scalar;
    measurement m: scalar { model = y; variance = -1; }
}

fn main() {}
