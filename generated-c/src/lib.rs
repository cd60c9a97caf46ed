//! The C99 output of every spec of `estimator-spec/specs/`, compiled by `build.rs` with the
//! `cc` crate (`-std=c99 -ffp-contract=off -fno-fast-math`, warnings as errors), and
//! [`CFilter`]: an [`estimator_core::Filter`] over one of them, calling its C functions
//! through FFI, so the tests hold the C filter to the Rust module of the same spec bit for
//! bit (`tests/tests/c_backend.rs`).
//!
//! `generated_c::f64::tracking::filter()` is the f64 tracking filter (C prefix
//! `tracking_f64`); [`for_each_filter!`] iterates the spec names, as the `generated`
//! crate's macro does. Test glue, not a product crate: an unknown reject code from C
//! panics.

use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::OnceLock;

use estimator_core::filter::RowResult;
use estimator_core::{Filter, Innovation, Reject, Scalar, Span};

include!(concat!(env!("OUT_DIR"), "/filters.rs"));

/// `<prefix>_innovation`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct CInnovation<S> {
    pub nu: S,
    pub s: S,
}

/// `<prefix>_span`.
#[repr(C)]
#[derive(Debug)]
pub struct CSpan {
    pub name: *const c_char,
    pub offset: u32,
    pub len: u32,
}

type FilterPtr = *mut c_void;

/// Inputs a call pads on the stack (more: on the heap).
const STACK_INPUTS: usize = 16;

/// The functions of one C filter (see `build.rs` for the shims).
pub struct Api<S: 'static> {
    pub prefix: &'static str,
    pub shim_size: unsafe extern "C" fn() -> u32,
    pub init: unsafe extern "C" fn(FilterPtr),
    pub shim_x: unsafe extern "C" fn(FilterPtr) -> *mut S,
    pub shim_p: unsafe extern "C" fn(FilterPtr) -> *mut S,
    pub shim_params: unsafe extern "C" fn(FilterPtr) -> *mut c_void,
    pub shim_predict: unsafe extern "C" fn(FilterPtr, S, *const S),
    pub shim_update_row:
        unsafe extern "C" fn(FilterPtr, u32, S, *const S, *mut CInnovation<S>) -> i32,
    pub shim_update_measurement: unsafe extern "C" fn(
        FilterPtr,
        u32,
        *const S,
        u32,
        *const S,
        *mut i32,
        *mut CInnovation<S>,
    ) -> bool,
    pub shim_set_row_enabled: unsafe extern "C" fn(FilterPtr, u32, bool),
    pub set_inhibited: unsafe extern "C" fn(FilterPtr, u32, bool),
    pub state_name: unsafe extern "C" fn(u32) -> *const c_char,
    pub row_name: unsafe extern "C" fn(u32) -> *const c_char,
    pub block: unsafe extern "C" fn(u32) -> *const CSpan,
    pub measurement: unsafe extern "C" fn(u32) -> *const CSpan,
    pub input: unsafe extern "C" fn(u32) -> *const CSpan,
    pub quaternion: unsafe extern "C" fn(u32) -> *const CSpan,
    pub cov_slot: unsafe extern "C" fn(u32, u32) -> i32,
    pub param_name: unsafe extern "C" fn(u32) -> *const c_char,
    pub param: unsafe extern "C" fn(*mut c_void, *const c_char, *mut u32) -> *mut S,
    pub meta: OnceLock<Meta>,
}

/// What the C tables say, read once: names and spans as Rust strings.
#[derive(Debug)]
pub struct Meta {
    name: String,
    states: Vec<String>,
    rows: Vec<String>,
    blocks: Vec<(String, usize, usize)>,
    measurements: Vec<(String, usize, usize)>,
    inputs: Vec<(String, usize, usize)>,
    quaternions: Vec<(usize, usize)>,
    params: Vec<String>,
    n_cov: usize,
}

/// A C string of the filter's static tables (null: `None`).
fn text(p: *const c_char) -> Option<String> {
    // SAFETY: the C functions return null or a pointer to a static NUL-terminated literal.
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// Every entry of a table read by index until the first null.
fn strings(get: unsafe extern "C" fn(u32) -> *const c_char) -> Vec<String> {
    // SAFETY: the lookups take any index and return null past their table.
    (0u32..).map_while(|k| text(unsafe { get(k) })).collect()
}

fn spans(get: unsafe extern "C" fn(u32) -> *const CSpan) -> Vec<(String, usize, usize)> {
    (0u32..)
        .map_while(|k| {
            // SAFETY: null past the table, else a pointer to a static span.
            let span = unsafe { get(k).as_ref() }?;
            let name = text(span.name).unwrap_or_default();
            Some((name, span.offset as usize, span.len as usize))
        })
        .collect()
}

impl<S: Scalar> Api<S> {
    fn meta(&'static self) -> &'static Meta {
        self.meta.get_or_init(|| {
            let states = strings(self.state_name);
            let n = states.len() as u32;
            // SAFETY: the layout lookup takes any indices.
            let n_cov = (0..n)
                .flat_map(|i| (i..n).map(move |j| (i, j)))
                .filter(|&(i, j)| unsafe { (self.cov_slot)(i, j) } >= 0)
                .count();
            Meta {
                name: self
                    .prefix
                    .rsplit_once('_')
                    .map_or(self.prefix, |(n, _)| n)
                    .to_owned(),
                states,
                rows: strings(self.row_name),
                blocks: spans(self.block),
                measurements: spans(self.measurement),
                inputs: spans(self.input),
                quaternions: spans(self.quaternion)
                    .into_iter()
                    .map(|(_, o, l)| (o, l))
                    .collect(),
                params: strings(self.param_name),
                n_cov,
            }
        })
    }
}

/// One C filter: its `<prefix>_filter` struct in Rust-owned memory, driven through its C
/// functions. Cloning copies the struct (it holds no pointers).
#[derive(Clone)]
pub struct CFilter<S: 'static> {
    api: &'static Api<S>,
    storage: Vec<u64>,
}

impl<S: Scalar> CFilter<S> {
    /// A filter with the spec's defaults (`<prefix>_init`).
    pub fn new(api: &'static Api<S>) -> Self {
        // SAFETY: plain functions of the C filter; the storage is 8-byte aligned (u64) and
        // at least `sizeof(<prefix>_filter)` bytes.
        let size = unsafe { (api.shim_size)() } as usize;
        let mut f = CFilter {
            api,
            storage: vec![0; size.div_ceil(8)],
        };
        unsafe { (api.init)(f.ptr()) };
        f
    }

    fn ptr(&mut self) -> FilterPtr {
        self.storage.as_mut_ptr().cast()
    }

    /// For the C functions that only compute an address inside the struct.
    fn const_ptr(&self) -> FilterPtr {
        self.storage.as_ptr().cast_mut().cast()
    }

    fn meta(&self) -> &'static Meta {
        self.api.meta()
    }

    /// `call` with the flat inputs padded with zeros (or cut) to the filter's input length:
    /// `inputs` itself when it is long enough, else a copy, on the stack for up to
    /// [`STACK_INPUTS`] inputs (so a step of a filter with few inputs allocates nothing,
    /// as the Rust module does not: the benchmarks time both).
    fn with_inputs<R>(&self, inputs: &[S], call: impl FnOnce(*const S) -> R) -> R {
        let n = self.input_len();
        if n > 0 && inputs.len() >= n {
            return call(inputs.as_ptr());
        }
        let fill = |v: &mut [S]| {
            for (slot, &u) in v.iter_mut().zip(inputs.iter().take(n)) {
                *slot = u;
            }
        };
        if n <= STACK_INPUTS {
            let mut v = [S::ZERO; STACK_INPUTS];
            fill(&mut v);
            call(v.as_ptr())
        } else {
            let mut v = vec![S::ZERO; n];
            fill(&mut v);
            call(v.as_ptr())
        }
    }
}

/// A C reject code and innovation as the Rust result.
fn result<S: Scalar>(code: i32, innovation: CInnovation<S>) -> RowResult<S> {
    match code {
        0 => Ok(Innovation {
            nu: innovation.nu,
            s: innovation.s,
        }),
        k => match usize::try_from(k - 1).ok().and_then(|k| Reject::ALL.get(k)) {
            Some(&r) => Err(r),
            None => panic!("the C filter returned the unknown reject code {k}"),
        },
    }
}

impl<S: Scalar> Filter for CFilter<S> {
    type Scalar = S;

    fn name(&self) -> &str {
        &self.meta().name
    }
    fn state_name(&self, i: usize) -> Option<&str> {
        self.meta().states.get(i).map(String::as_str)
    }
    fn row_name(&self, r: usize) -> Option<&str> {
        self.meta().rows.get(r).map(String::as_str)
    }
    fn block(&self, k: usize) -> Option<Span<'_>> {
        let (name, offset, len) = self.meta().blocks.get(k)?;
        Some(Span {
            name,
            offset: *offset,
            len: *len,
        })
    }
    fn measurement(&self, m: usize) -> Option<Span<'_>> {
        let (name, offset, len) = self.meta().measurements.get(m)?;
        Some(Span {
            name,
            offset: *offset,
            len: *len,
        })
    }
    fn input(&self, k: usize) -> Option<Span<'_>> {
        let (name, offset, len) = self.meta().inputs.get(k)?;
        Some(Span {
            name,
            offset: *offset,
            len: *len,
        })
    }
    fn input_len(&self) -> usize {
        self.meta().inputs.iter().map(|(_, _, l)| l).sum()
    }
    fn quaternion_blocks(&self) -> &[(usize, usize)] {
        &self.meta().quaternions
    }
    fn state(&self) -> &[S] {
        // SAFETY: `x` is an array of N_STATES scalars inside the storage, which lives and
        // is borrowed as long as the slice.
        unsafe {
            let x = (self.api.shim_x)(self.const_ptr());
            std::slice::from_raw_parts(x, self.meta().states.len())
        }
    }
    fn state_mut(&mut self) -> &mut [S] {
        let n = self.meta().states.len();
        // SAFETY: as `state`, borrowed mutably.
        unsafe { std::slice::from_raw_parts_mut((self.api.shim_x)(self.ptr()), n) }
    }
    fn covariance(&self) -> &[S] {
        // SAFETY: `p` is an array of N_COV scalars inside the storage.
        unsafe {
            let p = (self.api.shim_p)(self.const_ptr());
            std::slice::from_raw_parts(p, self.meta().n_cov)
        }
    }
    fn covariance_mut(&mut self) -> &mut [S] {
        let n = self.meta().n_cov;
        // SAFETY: as `covariance`, borrowed mutably.
        unsafe { std::slice::from_raw_parts_mut((self.api.shim_p)(self.ptr()), n) }
    }
    fn covariance_slot(&self, i: usize, j: usize) -> Option<usize> {
        let (i, j) = (u32::try_from(i).ok()?, u32::try_from(j).ok()?);
        // SAFETY: takes any indices.
        usize::try_from(unsafe { (self.api.cov_slot)(i, j) }).ok()
    }
    fn param_name(&self, k: usize) -> Option<&str> {
        self.meta().params.get(k).map(String::as_str)
    }
    fn param(&self, name: &str) -> Option<&[S]> {
        let name = CString::new(name).ok()?;
        let mut len = 0u32;
        // SAFETY: the lookup only computes the field's address inside the storage.
        unsafe {
            let params = (self.api.shim_params)(self.const_ptr());
            let v = (self.api.param)(params, name.as_ptr(), &mut len);
            (!v.is_null()).then(|| std::slice::from_raw_parts(v.cast_const(), len as usize))
        }
    }
    fn param_mut(&mut self, name: &str) -> Option<&mut [S]> {
        let name = CString::new(name).ok()?;
        let mut len = 0u32;
        // SAFETY: as `param`, borrowed mutably.
        unsafe {
            let params = (self.api.shim_params)(self.ptr());
            let v = (self.api.param)(params, name.as_ptr(), &mut len);
            (!v.is_null()).then(|| std::slice::from_raw_parts_mut(v, len as usize))
        }
    }
    fn predict(&mut self, dt: S, inputs: &[S]) {
        let (api, f) = (self.api, self.ptr());
        // SAFETY: `u` holds the filter's inputs.
        self.with_inputs(inputs, |u| unsafe { (api.shim_predict)(f, dt, u) })
    }
    fn update_row(&mut self, row: usize, y: S, inputs: &[S]) -> RowResult<S> {
        let Some(row) = u32::try_from(row)
            .ok()
            .filter(|&r| (r as usize) < self.meta().rows.len())
        else {
            return Err(Reject::Disabled);
        };
        let (api, f) = (self.api, self.ptr());
        let mut innovation = CInnovation::default();
        // SAFETY: a known row, the inputs and an innovation to write.
        let code = self.with_inputs(inputs, |u| unsafe {
            (api.shim_update_row)(f, row, y, u, &mut innovation)
        });
        result(code, innovation)
    }
    fn update_measurement(
        &mut self,
        m: usize,
        ys: &[S],
        inputs: &[S],
        out: &mut [RowResult<S>],
    ) -> bool {
        let Some(&(_, _, len)) = self.meta().measurements.get(m) else {
            return false;
        };
        if ys.len() != len || out.len() != len {
            return false;
        }
        let (api, f) = (self.api, self.ptr());
        let mut codes = vec![0i32; len];
        let mut innovations = vec![CInnovation::default(); len];
        // SAFETY: `len` values, results and innovations; `m` and `len` checked by C too.
        let ok = self.with_inputs(inputs, |u| unsafe {
            (api.shim_update_measurement)(
                f,
                m as u32,
                ys.as_ptr(),
                len as u32,
                u,
                codes.as_mut_ptr(),
                innovations.as_mut_ptr(),
            )
        });
        if ok {
            for ((slot, &code), &innovation) in out.iter_mut().zip(&codes).zip(&innovations) {
                *slot = result(code, innovation);
            }
        }
        ok
    }
    fn set_row_enabled(&mut self, row: usize, on: bool) {
        if let Ok(row) = u32::try_from(row) {
            // SAFETY: out-of-range rows are ignored by C.
            unsafe { (self.api.shim_set_row_enabled)(self.ptr(), row, on) }
        }
    }
    fn set_inhibited(&mut self, i: usize, on: bool) {
        if let Ok(i) = u32::try_from(i) {
            // SAFETY: out-of-range states are ignored by C.
            unsafe { (self.api.set_inhibited)(self.ptr(), i, on) }
        }
    }
}
