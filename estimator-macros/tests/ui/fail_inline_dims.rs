// Shapes: a matrix times a vector of the wrong length, a sum of different shapes, a
// model of the wrong shape (reported over the whole expression).

estimator_macros::estimator! {
    estimator dims;
    period dt = 0.1;
    state q: quat;
    state w: vec3;
    param S: mat3x3 = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
    measurement gyro: vec3 { model = S * q; variance = 1; }
    measurement mag: vec3 { model = w + q; variance = 1; }
    measurement z: scalar { model = w + 2 * w; variance = 1; }
}

fn main() {}
