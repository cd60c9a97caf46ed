//! Feature `c-filter`: the generated C99 tracking filter (`tracking.c`, compiled by
//! `arm-none-eabi-gcc` in `build.rs`) behind the Rust module's method names, so
//! `replay.rs` drives it with the same calls in the same order.
//!
//! [`Filter`] mirrors `tracking_filter` field for field (`#[repr(C)]`: the state, the
//! packed covariance, the parameters — all `float` —, the two mask word arrays); the
//! firmware prints `sizeof(tracking_filter)` next to `size_of::<Filter>()` and the host
//! test checks them equal. The reject codes come back as `Reject` values.

pub use generated::f32::tracking::{Innovation, Reject};
use generated::f32::tracking::{N_COV, N_STATES};

include!(concat!(env!("OUT_DIR"), "/c_layout.rs"));

/// `tracking_filter.x`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct State {
    pub x: [f32; N_STATES],
}

/// `tracking_filter.p`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct Covariance {
    pub p: [f32; N_COV],
}

/// `tracking_filter`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct Filter {
    pub state: State,
    pub cov: Covariance,
    params: [f32; PARAM_SCALARS],
    inhibit: [u64; STATE_WORDS],
    rows: [u64; ROW_WORDS],
}

/// `tracking_inputs` (the spec has none: one unused member).
#[repr(C)]
#[derive(Clone, Copy, Default)]
pub struct Inputs {
    unused: f32,
}

/// `tracking_innovation`.
#[repr(C)]
#[derive(Clone, Copy)]
struct CInnovation {
    nu: f32,
    s: f32,
}

extern "C" {
    fn tracking_init(f: *mut Filter);
    fn tracking_predict(f: *mut Filter, dt: f32, inputs: *const Inputs);
    fn tracking_update_gyro(f: *mut Filter, y: *const f32, r: *mut i32, i: *mut CInnovation);
    fn tracking_update_accel(f: *mut Filter, y: *const f32, r: *mut i32, i: *mut CInnovation);
    fn tracking_update_mag(f: *mut Filter, y: *const f32, r: *mut i32, i: *mut CInnovation);
    fn tracking_update_gps_pos(f: *mut Filter, y: *const f32, r: *mut i32, i: *mut CInnovation);
    fn tracking_update_gps_vel(f: *mut Filter, y: *const f32, r: *mut i32, i: *mut CInnovation);
    fn tracking_sizeof_filter() -> u32;
}

/// `sizeof(tracking_filter)` as the C compiler lays it out.
pub fn c_size() -> u32 {
    // SAFETY: a constant function of the C glue.
    unsafe { tracking_sizeof_filter() }
}

/// A C reject code (`tracking_reject`) as the Rust result: codes 1 to 6 are
/// `Reject::ALL` in order (looked up in that table, not matched: a six-way match compiles
/// to a jump table, an indirect branch the stack analysis cannot follow); any other code
/// reads as `Disabled`.
fn result(code: i32, innovation: CInnovation) -> Result<Innovation, Reject> {
    if code == 0 {
        return Ok(Innovation {
            nu: innovation.nu,
            s: innovation.s,
        });
    }
    let reason = usize::try_from(code.wrapping_sub(1))
        .ok()
        .and_then(|k| Reject::ALL.get(k).copied())
        .unwrap_or(Reject::Disabled);
    Err(reason)
}

/// The results of one three-row vector update of the C filter.
fn results(codes: [i32; 3], innovations: [CInnovation; 3]) -> [Result<Innovation, Reject>; 3] {
    // Destructured, not indexed: no bounds check (and so no panic path) at any opt-level.
    let ([c0, c1, c2], [i0, i1, i2]) = (codes, innovations);
    [result(c0, i0), result(c1, i1), result(c2, i2)]
}

/// The vector updates as methods, each calling its C function directly (no function
/// pointer: the firmware figures bound every call's stack statically).
macro_rules! vector_updates {
    ($($method:ident = $c:ident),* $(,)?) => {
        impl Filter {
            $(
                #[doc = concat!("`", stringify!($c), "`: the three rows fused.")]
                pub fn $method(&mut self, y: [f32; 3]) -> [Result<Innovation, Reject>; 3] {
                    let mut codes = [0i32; 3];
                    let mut innovations = [CInnovation { nu: 0.0, s: 0.0 }; 3];
                    // SAFETY: three values, codes and innovations, as the C function takes;
                    // `self` has the layout of `tracking_filter`.
                    unsafe {
                        $c(self, y.as_ptr(), codes.as_mut_ptr(), innovations.as_mut_ptr())
                    };
                    results(codes, innovations)
                }
            )*
        }
    };
}

vector_updates! {
    update_gyro = tracking_update_gyro,
    update_accel = tracking_update_accel,
    update_mag = tracking_update_mag,
    update_gps_pos = tracking_update_gps_pos,
    update_gps_vel = tracking_update_gps_vel,
}

impl Filter {
    /// `tracking_init`: the spec's initial state, covariance and parameters.
    pub fn new() -> Self {
        let mut f = Filter {
            state: State { x: [0.0; N_STATES] },
            cov: Covariance { p: [0.0; N_COV] },
            params: [0.0; PARAM_SCALARS],
            inhibit: [0; STATE_WORDS],
            rows: [0; ROW_WORDS],
        };
        // SAFETY: `f` has the layout of `tracking_filter`.
        unsafe { tracking_init(&mut f) };
        f
    }

    pub fn predict(&mut self, dt: f32, inputs: &Inputs) {
        // SAFETY: as `new`; the inputs struct is `tracking_inputs`.
        unsafe { tracking_predict(self, dt, inputs) }
    }
}
