// Names: a typo (with a suggestion) and a name defined twice.

estimator_macros::estimator! {
    estimator names;
    period dt = 0.1;
    state pos: vec3;
    state vel: vec3 { noise density = 0.1; }
    process { pos = pos + dt * velo; }
    param vel: scalar = 1;
    measurement gps: vec3 { model = pos; variance = 1; }
}

fn main() {}
