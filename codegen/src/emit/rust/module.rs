//! The module around the functions: constants and tables, the `State`, `Covariance`,
//! `Params` and `Inputs` types, the `Row` enum, the `Filter` struct with its constructor,
//! one method per IR function, the run-time dispatchers, and `estimator_core::Filter`.

use estimator_spec::model::{Estimator, Precision, Type};
use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};

use super::body::{scalar_literal, BodyPrinter};
use super::names::Namer;
use crate::ir::{FilterIr, Function, FunctionKind};
use crate::lower::LoweredFilter;

/// Prints one module.
pub(super) struct Module<'a> {
    lf: &'a LoweredFilter,
    ir: &'a FilterIr,
    spec: &'a Estimator,
    precision: Precision,
    namer: Namer,
}

impl<'a> Module<'a> {
    pub(super) fn new(lf: &'a LoweredFilter, ir: &'a FilterIr, precision: Precision) -> Self {
        Module {
            lf,
            ir,
            spec: &lf.spec,
            precision,
            namer: Namer::new(lf),
        }
    }

    pub(super) fn tokens(&self) -> TokenStream {
        let lf = self.lf;
        let scalar = match self.precision {
            Precision::F32 => quote!(f32),
            Precision::F64 => quote!(f64),
        };
        let n_states = Literal::usize_unsuffixed(lf.spec.state_len());
        let n_cov = Literal::usize_unsuffixed(lf.covariance.stored());
        let n_rows = Literal::usize_unsuffixed(lf.rows.len());
        let n_params = Literal::usize_unsuffixed(self.runtime_param_len());
        let n_inputs = Literal::usize_unsuffixed(lf.spec.input_len());
        let name = &lf.spec.name;
        let doc = doc_attr(&lf.spec.doc);
        let fixed_doc = self.fixed_doc();
        let blocks_doc = format!(
            "Independent sub-filters found by the covariance analysis: {}.",
            lf.covariance
                .blocks
                .iter()
                .map(|b| lf.block_label(b))
                .collect::<Vec<_>>()
                .join("; ")
        );
        let tables = self.tables();
        let index_consts = self.index_consts();
        let state_struct = self.state_struct();
        let cov_struct = self.covariance_struct();
        let params_struct = self.params_struct();
        let inputs_struct = self.inputs_struct();
        let row_enum = self.row_enum();
        let masks = self.mask_types();
        let init = self.init_fn();
        let functions: Vec<TokenStream> = self
            .ir
            .functions()
            .enumerate()
            .map(|(k, f)| self.function(f, k))
            .collect();
        let dispatch = self.dispatch_fn();
        let measurement_dispatch = self.measurement_dispatch_fn();
        let renormalize = self.renormalize_fn();
        let filter_impl = self.filter_trait_impl();
        let clock_fields = self.clock_fields();
        quote! {
            #doc
            #[doc = #blocks_doc]
            #fixed_doc
            pub const NAME: &str = #name;
            /// Scalar type of this filter.
            pub type Scalar = #scalar;
            /// Number of scalar states.
            pub const N_STATES: usize = #n_states;
            /// Number of stored (structurally non-zero, upper-triangle) covariance entries.
            pub const N_COV: usize = #n_cov;
            /// Number of scalar measurement rows.
            pub const N_ROWS: usize = #n_rows;
            /// Number of scalar model parameters (see [`Params::model`]).
            pub const N_PARAMS: usize = #n_params;
            /// Number of scalar inputs.
            pub const N_INPUTS: usize = #n_inputs;
            #tables
            /// Index constants: the first element of each block, its length, and every element.
            pub mod idx {
                #index_consts
            }
            #state_struct
            #cov_struct
            #params_struct
            #inputs_struct
            #row_enum
            pub use estimator_core::Reject;
            /// What a fused row reports: the innovation `ν = y − h(x)` and its variance `s`.
            pub type Innovation = estimator_core::Innovation<Scalar>;
            #masks
            /// The filter: state, packed covariance and runtime parameters.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Filter {
                pub state: State,
                pub cov: Covariance,
                pub params: Params,
                /// Inhibited (frozen) states: their gain is forced to zero; the covariance stays
                /// that of the updated filter with that gain (Joseph form): the frozen×frozen
                /// block is left as it is, every other entry gets the usual correction.
                pub inhibit: StateMask,
                /// Rows that [`Filter::update_row`] and the vector updates fuse.
                pub rows: RowMask,
                #clock_fields
            }
            impl Default for Filter {
                fn default() -> Self {
                    Self::new()
                }
            }
            impl Filter {
                #init
                #(#functions)*
                #dispatch
                #measurement_dispatch
                #renormalize
            }
            #filter_impl
        }
    }

    fn runtime_param_len(&self) -> usize {
        self.spec
            .params
            .iter()
            .enumerate()
            .filter(|(k, _)| !self.lf.is_fixed(*k))
            .map(|(_, p)| p.ty.len())
            .sum()
    }

    fn fixed_doc(&self) -> TokenStream {
        let lines: Vec<String> = self
            .lf
            .fixed_params
            .iter()
            .map(|&k| {
                let p = &self.spec.params[k];
                format!(" - `{}` = {:?}", p.name, p.default)
            })
            .collect();
        if lines.is_empty() {
            return quote!();
        }
        let head =
            " Parameters fixed at generation time (folded into the code, not in [`Params`]):";
        quote!(#[doc = #head] #(#[doc = #lines])*)
    }

    /// Names, layouts and the tables the shared correction walks.
    fn tables(&self) -> TokenStream {
        let lf = self.lf;
        let state_names: Vec<String> = lf.spec.state_element_names();
        let row_names: Vec<&str> = lf.rows.iter().map(|r| r.name.as_str()).collect();
        let n_meas = Literal::usize_unsuffixed(self.ir.measurements.len());
        let meas_names: Vec<&str> = self
            .ir
            .measurements
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        let meas_rows: Vec<TokenStream> = self
            .ir
            .measurements
            .iter()
            .map(|m| {
                let (first, len) = (m.first_row, m.rows);
                quote!((#first, #len))
            })
            .collect();
        let cov_rows: Vec<usize> = lf.covariance.entries.iter().map(|&(i, _)| i).collect();
        let cov_cols: Vec<usize> = lf.covariance.entries.iter().map(|&(_, j)| j).collect();
        let spans = |items: Vec<(String, usize, usize)>| -> TokenStream {
            let items = items.into_iter().map(|(name, offset, len)| {
                quote!(estimator_core::Span { name: #name, offset: #offset, len: #len })
            });
            quote!([#(#items),*])
        };
        let blocks = spans(
            lf.spec
                .states
                .iter()
                .map(|s| (s.name.clone(), s.offset, s.len()))
                .collect(),
        );
        let n_blocks = Literal::usize_unsuffixed(lf.spec.states.len());
        let measurements = spans(
            self.ir
                .measurements
                .iter()
                .map(|m| (m.name.clone(), m.first_row, m.rows))
                .collect(),
        );
        let offsets = lf.spec.input_offsets();
        let inputs = spans(
            lf.spec
                .inputs
                .iter()
                .zip(&offsets)
                .map(|(u, &o)| (u.name.clone(), o, u.ty.len()))
                .collect(),
        );
        let n_input_blocks = Literal::usize_unsuffixed(lf.spec.inputs.len());
        let row_end = match &self.ir.row_end {
            Some(ends) => quote!(Some(&[#(#ends),*])),
            None => quote!(None),
        };
        let renorm: Vec<TokenStream> = self
            .ir
            .renormalize
            .iter()
            .map(|&(o, l)| quote!((#o, #l)))
            .collect();
        let n_renorm = Literal::usize_unsuffixed(renorm.len());
        quote! {
            /// Names of the state elements, in state-vector order.
            pub const STATE_NAMES: [&str; N_STATES] = [#(#state_names),*];
            /// Names of the measurement rows, in row order.
            pub const ROW_NAMES: [&str; N_ROWS] = [#(#row_names),*];
            /// Names of the measurements, in spec order.
            pub const MEASUREMENT_NAMES: [&str; #n_meas] = [#(#meas_names),*];
            /// Per measurement: its first row (an index into [`ROW_NAMES`]) and its number of rows.
            pub const MEASUREMENT_ROWS: [(usize, usize); #n_meas] = [#(#meas_rows),*];
            /// The state blocks: name, first element, length.
            pub const BLOCKS: [estimator_core::Span<'static>; #n_blocks] = #blocks;
            /// The measurements: name, first row, number of rows.
            pub const MEASUREMENTS: [estimator_core::Span<'static>; #n_meas] = #measurements;
            /// The inputs: name, offset in the flat input vector, length.
            pub const INPUTS: [estimator_core::Span<'static>; #n_input_blocks] = #inputs;
            /// Row of each packed covariance slot.
            pub const COV_ROW: [usize; N_COV] = [#(#cov_rows),*];
            /// Column of each packed covariance slot (`COV_ROW[k] <= COV_COL[k]`).
            pub const COV_COL: [usize; N_COV] = [#(#cov_cols),*];
            /// The packed layout, for the shared correction.
            pub const LAYOUT: estimator_core::correct::Layout<'static> = estimator_core::correct::Layout {
                row: &COV_ROW,
                col: &COV_COL,
                row_end: #row_end,
            };
            /// The quaternion blocks (first element, length) the shared correction renormalises.
            pub const RENORMALIZE: [(usize, usize); #n_renorm] = [#(#renorm),*];
        }
    }

    fn scalar_lit(&self, v: f64) -> TokenStream {
        scalar_literal(v, self.precision)
    }

    fn scalar_array(&self, values: &[f64]) -> TokenStream {
        let items: Vec<TokenStream> = values.iter().map(|&v| self.scalar_lit(v)).collect();
        quote!([#(#items),*])
    }

    fn index_consts(&self) -> TokenStream {
        let mut out = TokenStream::new();
        for s in &self.spec.states {
            let base = format_ident!("{}", s.name.to_uppercase());
            let len = format_ident!("{}_LEN", s.name.to_uppercase());
            let (off, n) = (s.offset, s.len());
            let doc = doc_attr(&s.doc);
            out.extend(quote! {
                #doc
                pub const #base: usize = #off;
                pub const #len: usize = #n;
            });
            if s.ty != Type::Scalar {
                for i in 0..n {
                    let el = format_ident!("{}_{}", s.name.to_uppercase(), i);
                    let v = off + i;
                    out.extend(quote!(pub const #el: usize = #v;));
                }
            }
        }
        out
    }

    fn state_struct(&self) -> TokenStream {
        let accessors: Vec<TokenStream> = self
            .spec
            .states
            .iter()
            .map(|s| {
                let name = format_ident!("{}", s.name);
                let doc = doc_attr(&s.doc);
                let idx: Vec<usize> = (s.offset..s.offset + s.len()).collect();
                let n = s.len();
                if s.ty == Type::Scalar {
                    let i = s.offset;
                    let pat = self.state_pattern_selecting(&[i]);
                    let var = format_ident!("v{}", i);
                    quote! { #doc pub fn #name(&self) -> Scalar { let #pat = self.x; #var } }
                } else {
                    let pat = self.state_pattern_selecting(&idx);
                    let vars: Vec<Ident> = idx.iter().map(|i| format_ident!("v{}", i)).collect();
                    quote! { #doc pub fn #name(&self) -> [Scalar; #n] { let #pat = self.x; [#(#vars),*] } }
                }
            })
            .collect();
        quote! {
            /// The state vector, in block order (see [`idx`] and [`STATE_NAMES`]).
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct State {
                pub x: [Scalar; N_STATES],
            }
            impl State {
                #(#accessors)*
            }
        }
    }

    /// `[_, _, v3, v4, _, ...]`: a destructuring pattern binding only the given elements.
    fn state_pattern_selecting(&self, keep: &[usize]) -> TokenStream {
        let items: Vec<TokenStream> = (0..self.spec.state_len())
            .map(|i| {
                if keep.contains(&i) {
                    let v = format_ident!("v{}", i);
                    quote!(#v)
                } else {
                    quote!(_)
                }
            })
            .collect();
        quote!([#(#items),*])
    }

    fn covariance_struct(&self) -> TokenStream {
        let arms: Vec<TokenStream> = self
            .lf
            .covariance
            .entries
            .iter()
            .enumerate()
            .map(|(k, &(i, j))| quote!((#i, #j) => Some(#k),))
            .collect();
        quote! {
            /// The covariance P, packed: only the stored upper-triangle entries, in the order of
            /// [`COV_ROW`] / [`COV_COL`]. Every other entry is structurally zero.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Covariance {
                pub p: [Scalar; N_COV],
            }
            impl Covariance {
                /// The packed slot of entry (i, j), either order; `None` if structurally zero.
                pub const fn slot(i: usize, j: usize) -> Option<usize> {
                    let (a, b) = if i <= j { (i, j) } else { (j, i) };
                    match (a, b) {
                        #(#arms)*
                        _ => None,
                    }
                }
                /// Entry (i, j) of P (zero where structurally zero or out of range).
                pub fn get(&self, i: usize, j: usize) -> Scalar {
                    match Self::slot(i, j) {
                        Some(k) => match self.p.get(k) {
                            Some(v) => *v,
                            None => 0.0,
                        },
                        None => 0.0,
                    }
                }
            }
        }
    }

    fn params_struct(&self) -> TokenStream {
        let mut fields = TokenStream::new();
        let mut defaults = TokenStream::new();
        let mut flat_get = Vec::new();
        let mut flat_set = Vec::new();
        let mut field_names: Vec<(String, bool)> = Vec::new();
        let mut k = 0usize;
        for (index, p) in self.spec.params.iter().enumerate() {
            if self.lf.is_fixed(index) {
                continue;
            }
            let name = format_ident!("{}", p.name);
            let doc = doc_attr(&p.doc);
            let n = p.ty.len();
            field_names.push((p.name.clone(), p.ty == Type::Scalar));
            if p.ty == Type::Scalar {
                fields.extend(quote!(#doc pub #name: Scalar,));
                let v = self.scalar_lit(p.default[0]);
                defaults.extend(quote!(#name: #v,));
                flat_get.push(quote!(self.#name));
                flat_set.push(quote!(self.#name = v[#k];));
                k += 1;
            } else {
                let what = format!("Row-major, {} elements ({}).", n, p.ty);
                fields.extend(quote!(#doc #[doc = #what] pub #name: [Scalar; #n],));
                let v = self.scalar_array(&p.default);
                defaults.extend(quote!(#name: #v,));
                for i in 0..n {
                    flat_get.push(quote!(self.#name[#i]));
                    flat_set.push(quote!(self.#name[#i] = v[#k];));
                    k += 1;
                }
            }
        }
        for s in &self.spec.states {
            if let Some(noise) = &s.noise {
                let name = format_ident!("q_{}", s.name);
                let n = s.len();
                let what = match noise.kind {
                    estimator_spec::model::NoiseKind::Density => format!(
                        "Process noise density of `{}` per element (discrete variance = {}·q).",
                        s.name, self.spec.period.name
                    ),
                    estimator_spec::model::NoiseKind::Variance => {
                        format!(
                            "Discrete process noise variance of `{}` per element.",
                            s.name
                        )
                    }
                };
                field_names.push((format!("q_{}", s.name), false));
                fields.extend(quote!(#[doc = #what] pub #name: [Scalar; #n],));
                let v = self.scalar_array(&noise.values);
                defaults.extend(quote!(#name: #v,));
            }
        }
        for m in &self.spec.measurements {
            let name = format_ident!("r_{}", m.name);
            field_names.push((format!("r_{}", m.name), false));
            field_names.push((format!("gate_{}", m.name), true));
            let n = m.ty.len();
            let what = format!("Noise variance of each row of `{}`.", m.name);
            fields.extend(quote!(#[doc = #what] pub #name: [Scalar; #n],));
            let v = self.scalar_array(&m.variance);
            defaults.extend(quote!(#name: #v,));
            let gate = format_ident!("gate_{}", m.name);
            let what = format!(
                "Innovation gate of `{}`: a row is rejected when ν² > γ·s (infinity: no gate).",
                m.name
            );
            fields.extend(quote!(#[doc = #what] pub #gate: Scalar,));
            let g = self.scalar_lit(m.gate.unwrap_or(f64::INFINITY));
            defaults.extend(quote!(#gate: #g,));
            field_names.push((format!("bound_{}", m.name), true));
            let bound = format_ident!("bound_{}", m.name);
            let what = format!(
                "Plausibility bound of `{}`: a row is rejected as out of range when |y| exceeds it (infinity: no bound).",
                m.name
            );
            fields.extend(quote!(#[doc = #what] pub #bound: Scalar,));
            let b = self.scalar_lit(m.bound.unwrap_or(f64::INFINITY));
            defaults.extend(quote!(#bound: #b,));
        }
        self.safeguard_params(&mut fields, &mut defaults, &mut field_names);
        let n_params = k;
        // A spec without runtime parameters reads nothing from the argument.
        let v_arg = format_ident!("{}", if n_params == 0 { "_v" } else { "v" });
        let names: Vec<&str> = field_names.iter().map(|(n, _)| n.as_str()).collect();
        let get_arms: Vec<TokenStream> = field_names
            .iter()
            .map(|(n, scalar)| {
                let f = format_ident!("{}", n);
                if *scalar {
                    quote!(#n => Some(core::slice::from_ref(&self.#f)),)
                } else {
                    quote!(#n => Some(&self.#f),)
                }
            })
            .collect();
        let set_arms: Vec<TokenStream> = field_names
            .iter()
            .map(|(n, scalar)| {
                let f = format_ident!("{}", n);
                if *scalar {
                    quote!(#n => Some(core::slice::from_mut(&mut self.#f)),)
                } else {
                    quote!(#n => Some(&mut self.#f),)
                }
            })
            .collect();
        let n_fields = names.len();
        quote! {
            /// Runtime parameters: the spec's parameters, process noises, measurement noises
            /// and gates, with the spec's defaults.
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Params {
                #fields
            }
            impl Default for Params {
                fn default() -> Self {
                    Params { #defaults }
                }
            }
            impl Params {
                /// The spec's runtime parameters flattened in declaration order (row-major).
                pub fn model(&self) -> [Scalar; N_PARAMS] {
                    [#(#flat_get),*]
                }
                /// Sets the spec's parameters from their flat form (see [`Params::model`]).
                pub fn set_model(&mut self, #v_arg: &[Scalar; #n_params]) {
                    #(#flat_set)*
                }
                /// The names of every field, for configuration by name.
                pub const FIELDS: [&'static str; #n_fields] = [#(#names),*];
                /// A field by name (`g0`, `S_a`, `q_<block>`, `r_<measurement>`,
                /// `gate_<measurement>`), row-major; `None` for an unknown name.
                pub fn field(&self, name: &str) -> Option<&[Scalar]> {
                    match name {
                        #(#get_arms)*
                        _ => None,
                    }
                }
                /// A field by name, writable (see [`Params::field`]).
                pub fn field_mut(&mut self, name: &str) -> Option<&mut [Scalar]> {
                    match name {
                        #(#set_arms)*
                        _ => None,
                    }
                }
            }
        }
    }

    fn inputs_struct(&self) -> TokenStream {
        let mut fields = TokenStream::new();
        let mut flat = Vec::new();
        let mut set = Vec::new();
        let mut k = 0usize;
        for u in &self.spec.inputs {
            let name = format_ident!("{}", u.name);
            let doc = doc_attr(&u.doc);
            let n = u.ty.len();
            if u.ty == Type::Scalar {
                fields.extend(quote!(#doc pub #name: Scalar,));
                flat.push(quote!(self.#name));
                set.push(quote!(#name: v[#k],));
                k += 1;
            } else {
                fields.extend(quote!(#doc pub #name: [Scalar; #n],));
                let items: Vec<TokenStream> = (k..k + n).map(|j| quote!(v[#j])).collect();
                set.push(quote!(#name: [#(#items),*],));
                for i in 0..n {
                    flat.push(quote!(self.#name[#i]));
                }
                k += n;
            }
        }
        quote! {
            /// Per-call inputs of `predict` and of the updates.
            #[derive(Clone, Copy, Debug, Default, PartialEq)]
            pub struct Inputs {
                #fields
            }
            impl Inputs {
                /// The inputs flattened in declaration order.
                pub fn flat(&self) -> [Scalar; N_INPUTS] {
                    [#(#flat),*]
                }
                /// Inputs from their flat form (see [`Inputs::flat`]).
                pub fn from_flat(v: &[Scalar; N_INPUTS]) -> Self {
                    let _ = v;
                    Inputs { #(#set)* }
                }
                /// Inputs from a flat slice (missing elements zero, extra ones ignored).
                pub fn from_slice(v: &[Scalar]) -> Self {
                    let mut flat = [0.0; N_INPUTS];
                    for (slot, value) in flat.iter_mut().zip(v) {
                        *slot = *value;
                    }
                    Self::from_flat(&flat)
                }
            }
        }
    }

    fn row_enum(&self) -> TokenStream {
        let variants: Vec<Ident> = self.lf.rows.iter().map(|r| row_variant(&r.name)).collect();
        let idx: Vec<usize> = (0..variants.len()).collect();
        quote! {
            /// Every scalar measurement row.
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
            pub enum Row {
                #(#variants),*
            }
            impl Row {
                /// All rows, in row order.
                pub const ALL: [Row; N_ROWS] = [#(Row::#variants),*];
                /// The row's index (into [`ROW_NAMES`], [`Row::ALL`]).
                pub const fn index(self) -> usize {
                    match self {
                        #(Row::#variants => #idx,)*
                    }
                }
            }
            impl From<Row> for usize {
                fn from(row: Row) -> usize {
                    row.index()
                }
            }
        }
    }

    fn init_fn(&self) -> TokenStream {
        let x = self.scalar_array(&self.spec.initial_state());
        let var = self.spec.initial_variance();
        let p: Vec<f64> = self
            .lf
            .covariance
            .entries
            .iter()
            .map(|&(i, j)| if i == j { var[i] } else { 0.0 })
            .collect();
        let p = self.scalar_array(&p);
        let clock = if self.spec.process.prediction_limit.is_some() {
            quote!(since_accepted: 0.0, prediction_resets: 0.0,)
        } else {
            TokenStream::new()
        };
        quote! {
            /// The spec's initial state, diagonal initial covariance and default parameters.
            pub fn new() -> Self {
                Filter {
                    state: State { x: #x },
                    cov: Covariance { p: #p },
                    params: Params::default(),
                    inhibit: StateMask::NONE,
                    rows: ALL_ROWS,
                    #clock
                }
            }
        }
    }

    /// The safeguards' parameter fields (`floor_<block>`, `ceiling_<block>`,
    /// `prediction_limit`), for a spec that has them.
    fn safeguard_params(
        &self,
        fields: &mut TokenStream,
        defaults: &mut TokenStream,
        names: &mut Vec<(String, bool)>,
    ) {
        for (bound, s, values) in crate::lower::program::safeguard_fields(self.spec) {
            let kind = bound.key();
            let name = format!("{kind}_{}", s.name);
            let ident = format_ident!("{}", name);
            let what = format!("Variance {kind} of each element of `{}`.", s.name);
            let n = values.len();
            fields.extend(quote!(#[doc = #what] pub #ident: [Scalar; #n],));
            let v = self.scalar_array(values);
            defaults.extend(quote!(#ident: #v,));
            names.push((name, false));
        }
        if let Some(limit) = self.spec.process.prediction_limit {
            let what = "Maximum prediction interval [s] without an accepted row before the uncertain states are reset.";
            fields.extend(quote!(#[doc = #what] pub prediction_limit: Scalar,));
            let v = self.scalar_lit(limit);
            defaults.extend(quote!(prediction_limit: #v,));
            names.push(("prediction_limit".to_owned(), true));
        }
    }

    /// The prediction limit's clock, for a spec with `prediction_limit = …;`.
    fn clock_fields(&self) -> TokenStream {
        if self.spec.process.prediction_limit.is_none() {
            return TokenStream::new();
        }
        quote! {
            /// Seconds predicted since the last accepted row (the prediction limit's clock).
            pub since_accepted: Scalar,
            /// How many times the prediction limit reset the uncertain states (counted in
            /// `Scalar`; see [`estimator_core::Filter::prediction_resets`]).
            pub prediction_resets: Scalar,
        }
    }

    fn mask_types(&self) -> TokenStream {
        let ws = Literal::usize_unsuffixed(self.spec.state_len().div_ceil(64).max(1));
        let wr = Literal::usize_unsuffixed(self.lf.rows.len().div_ceil(64).max(1));
        quote! {
            /// A set of states (bit i: state i), e.g. the states to inhibit.
            pub type StateMask = estimator_core::Mask<#ws>;
            /// A set of measurement rows (a [`Row`] or its index).
            pub type RowMask = estimator_core::Mask<#wr>;
            /// Every row.
            pub const ALL_ROWS: RowMask = RowMask::first(N_ROWS);
            /// A fusion schedule over the rows (see [`estimator_core::Schedule`]).
            pub type Schedule = estimator_core::Schedule<N_ROWS, #wr>;
        }
    }

    /// The statements of every function, in [`FilterIr::functions`] order.
    pub(super) fn bodies(&self) -> Vec<String> {
        self.ir
            .functions()
            .map(|f| BodyPrinter::new(self.lf, self.ir, &self.namer, self.precision, f).body())
            .collect()
    }

    /// One IR function as a method, with its doc and op-count comment; its body is the
    /// placeholder `__estc_body!(k);` for [`Self::bodies`]`[k]`.
    fn function(&self, f: &Function, k: usize) -> TokenStream {
        let k = Literal::usize_unsuffixed(k);
        let body = quote!(__estc_body!(#k););
        let name = format_ident!("{}", f.name);
        let doc = format!(" {}", f.doc);
        let counted = !matches!(f.kind, FunctionKind::Vector { fused: false, .. });
        let ops = if counted {
            let text = format!(" Ops: {}.", self.ir.ops(f));
            quote!(#[doc = #text])
        } else {
            quote!()
        };
        let inputs = if f.reads_inputs {
            quote!(inputs: &Inputs)
        } else {
            quote!(_inputs: &Inputs)
        };
        let signature = match f.kind {
            FunctionKind::Predict => {
                let dt = if reads_dt(&f.body) {
                    quote!(dt)
                } else {
                    quote!(_dt)
                };
                quote!(pub fn #name(&mut self, #dt: Scalar, #inputs))
            }
            FunctionKind::Row(_) if f.reads_inputs => quote! {
                pub fn #name(&mut self, y: Scalar, inputs: &Inputs) -> Result<Innovation, Reject>
            },
            FunctionKind::Row(_) => quote! {
                pub fn #name(&mut self, y: Scalar) -> Result<Innovation, Reject>
            },
            FunctionKind::Vector { measurement, .. } => {
                let n = Literal::usize_unsuffixed(self.lf.measurement_rows(measurement));
                let inputs = if f.reads_inputs {
                    quote!(, inputs: &Inputs)
                } else {
                    quote!()
                };
                quote! {
                    pub fn #name(&mut self, y: [Scalar; #n] #inputs) -> [Result<Innovation, Reject>; #n]
                }
            }
        };
        quote! {
            #[doc = #doc]
            #ops
            #[allow(clippy::too_many_lines, clippy::similar_names, unused_variables)]
            #signature {
                #body
            }
        }
    }

    /// `update_row`: one scalar row, chosen at run time.
    fn dispatch_fn(&self) -> TokenStream {
        let arms: Vec<TokenStream> = self
            .lf
            .rows
            .iter()
            .map(|r| {
                let v = row_variant(&r.name);
                let f = format_ident!("update_{}", r.name);
                if self.ir.rows[r.index].reads_inputs {
                    quote!(Row::#v => self.#f(y, inputs),)
                } else {
                    quote!(Row::#v => self.#f(y),)
                }
            })
            .collect();
        let inputs = if self.ir.rows.iter().any(|f| f.reads_inputs) {
            quote!(inputs)
        } else {
            quote!(_inputs)
        };
        quote! {
            /// Fuses one scalar row, chosen at run time.
            /// Rows switched off in [`Filter::rows`] are rejected with [`Reject::Disabled`].
            pub fn update_row(&mut self, row: Row, y: Scalar, #inputs: &Inputs) -> Result<Innovation, Reject> {
                if !self.rows.contains(row) {
                    return Err(Reject::Disabled);
                }
                match row {
                    #(#arms)*
                }
            }
        }
    }

    /// `update_measurement`: every row of one measurement, chosen at run time, through its
    /// vector update (or its one row function).
    fn measurement_dispatch_fn(&self) -> TokenStream {
        let lf = self.lf;
        let any_inputs = self.ir.rows.iter().any(|f| f.reads_inputs);
        let inputs_arg = if any_inputs {
            quote!(inputs)
        } else {
            quote!(_inputs)
        };
        let arms: Vec<TokenStream> = self
            .ir
            .measurements
            .iter()
            .enumerate()
            .map(|(m, meas)| {
                let rows = &lf.rows[meas.first_row..meas.first_row + meas.rows];
                let index = Literal::usize_unsuffixed(m);
                let pass = if rows.iter().any(|r| self.ir.rows[r.index].reads_inputs) {
                    quote!(, inputs)
                } else {
                    quote!()
                };
                let ys: Vec<Ident> = (0..rows.len()).map(|k| format_ident!("y{}", k)).collect();
                let outs: Vec<Ident> = (0..rows.len()).map(|k| format_ident!("out{}", k)).collect();
                let results: Vec<Ident> = (0..rows.len()).map(|k| format_ident!("r{}", k)).collect();
                let call = if meas.vector.is_none() {
                    let f = format_ident!("update_{}", rows[0].name);
                    let v = row_variant(&rows[0].name);
                    quote! {
                        let r0 = if self.rows.contains(Row::#v) { self.#f(*y0 #pass) } else { Err(Reject::Disabled) };
                    }
                } else {
                    let f = format_ident!("update_{}", meas.name);
                    quote!(let [#(#results),*] = self.#f([#(*#ys),*] #pass);)
                };
                quote! {
                    #index => match (y, out) {
                        ([#(#ys),*], [#(#outs),*]) => {
                            #call
                            #(*#outs = #results;)*
                            true
                        }
                        _ => false,
                    },
                }
            })
            .collect();
        quote! {
            /// Fuses every row of measurement `m` (an index into [`MEASUREMENT_NAMES`]):
            /// `y[k]` is the value of its row `k`, whose result goes to `out[k]`. Returns
            /// `false`, changing nothing, for an unknown `m` or slices of the wrong length.
            pub fn update_measurement(&mut self, m: usize, y: &[Scalar], #inputs_arg: &Inputs, out: &mut [Result<Innovation, Reject>]) -> bool {
                match m {
                    #(#arms)*
                    _ => false,
                }
            }
        }
    }

    fn renormalize_fn(&self) -> TokenStream {
        quote! {
            /// Renormalises every quaternion block of the state (a zero norm is left alone).
            pub fn renormalize(&mut self) {
                estimator_core::correct::renormalize(&mut self.state.x, &RENORMALIZE);
            }
        }
    }

    /// `estimator_core::Filter`: the filter by names and indices.
    fn filter_trait_impl(&self) -> TokenStream {
        let resets = if self.spec.process.prediction_limit.is_some() {
            quote! {
                fn prediction_resets(&self) -> u32 {
                    self.prediction_resets as u32
                }
            }
        } else {
            TokenStream::new()
        };
        quote! {
            impl estimator_core::Filter for Filter {
                type Scalar = Scalar;
                fn name(&self) -> &str {
                    NAME
                }
                fn state_name(&self, i: usize) -> Option<&str> {
                    STATE_NAMES.get(i).copied()
                }
                fn row_name(&self, r: usize) -> Option<&str> {
                    ROW_NAMES.get(r).copied()
                }
                fn block(&self, k: usize) -> Option<estimator_core::Span<'_>> {
                    BLOCKS.get(k).copied()
                }
                fn measurement(&self, m: usize) -> Option<estimator_core::Span<'_>> {
                    MEASUREMENTS.get(m).copied()
                }
                fn input(&self, k: usize) -> Option<estimator_core::Span<'_>> {
                    INPUTS.get(k).copied()
                }
                fn input_len(&self) -> usize {
                    N_INPUTS
                }
                fn quaternion_blocks(&self) -> &[(usize, usize)] {
                    &RENORMALIZE
                }
                fn state(&self) -> &[Scalar] {
                    &self.state.x
                }
                fn state_mut(&mut self) -> &mut [Scalar] {
                    &mut self.state.x
                }
                fn covariance(&self) -> &[Scalar] {
                    &self.cov.p
                }
                fn covariance_mut(&mut self) -> &mut [Scalar] {
                    &mut self.cov.p
                }
                fn covariance_slot(&self, i: usize, j: usize) -> Option<usize> {
                    Covariance::slot(i, j)
                }
                fn param_name(&self, k: usize) -> Option<&str> {
                    Params::FIELDS.get(k).copied()
                }
                #resets
                fn param(&self, name: &str) -> Option<&[Scalar]> {
                    self.params.field(name)
                }
                fn param_mut(&mut self, name: &str) -> Option<&mut [Scalar]> {
                    self.params.field_mut(name)
                }
                fn predict(&mut self, dt: Scalar, inputs: &[Scalar]) {
                    let inputs = Inputs::from_slice(inputs);
                    Filter::predict(self, dt, &inputs);
                }
                fn update_row(&mut self, row: usize, y: Scalar, inputs: &[Scalar]) -> Result<Innovation, Reject> {
                    match Row::ALL.get(row) {
                        Some(&r) => Filter::update_row(self, r, y, &Inputs::from_slice(inputs)),
                        None => Err(Reject::Disabled),
                    }
                }
                fn update_measurement(&mut self, m: usize, ys: &[Scalar], inputs: &[Scalar], out: &mut [Result<Innovation, Reject>]) -> bool {
                    Filter::update_measurement(self, m, ys, &Inputs::from_slice(inputs), out)
                }
                fn set_row_enabled(&mut self, row: usize, on: bool) {
                    self.rows.set(row, on);
                }
                fn set_inhibited(&mut self, i: usize, on: bool) {
                    self.inhibit.set(i, on);
                }
            }
        }
    }
}

/// Whether a statement list reads the period.
fn reads_dt(list: &[crate::ir::Stmt]) -> bool {
    use crate::ir::{Place, Rhs, Stmt};
    list.iter().any(|s| match s {
        Stmt::Let {
            rhs: Rhs::Load(Place::Dt),
            ..
        } => true,
        Stmt::Block(b) | Stmt::RowScope { body: b, .. } => reads_dt(b),
        Stmt::If {
            then, otherwise, ..
        } => reads_dt(then) || reads_dt(otherwise),
        _ => false,
    })
}

fn doc_attr(doc: &str) -> TokenStream {
    let lines: Vec<String> = doc.lines().map(|l| format!(" {}", l.trim())).collect();
    quote!(#(#[doc = #lines])*)
}

/// The `Row` variant of a row (`gyro_x` → `GyroX`), as the checker reserves it.
pub(super) fn row_variant(name: &str) -> Ident {
    format_ident!("{}", estimator_spec::row_variant_name(name))
}
