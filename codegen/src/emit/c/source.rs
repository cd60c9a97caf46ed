//! The source around the function bodies: the name and layout tables, the mask helpers,
//! the C counterparts of `estimator_core::correct` (`correct_masked`, `renormalize`, the
//! same operations in the same order), the constructor, one definition per IR function
//! (its comment, then its body from [`super::body`]), the run-time dispatchers, masks,
//! schedules, parameters by name and flat inputs.

use std::fmt::Write as _;

use estimator_spec::model::Type;

use super::api::{c_string, comment, Api};
use super::body::BodyPrinter;
use super::Precision;
use crate::ir::{Function, FunctionKind, Place, Reject, Rhs, Stmt};

impl Api<'_> {
    pub(super) fn source(&self) -> String {
        let mut c = String::new();
        self.banner(&mut c);
        let _ = writeln!(c, "#include \"{}.h\"\n", self.names.lower);
        c.push_str("#include <math.h>\n\n");
        c.push_str(
            "#if defined(__FAST_MATH__)\n\
             #error \"compile without -ffast-math: the filter's bits depend on IEEE arithmetic\"\n\
             #endif\n\
             #if defined(__FLT_EVAL_METHOD__) && __FLT_EVAL_METHOD__ != 0\n\
             #error \"the filter needs each operation rounded to its type (FLT_EVAL_METHOD 0)\"\n\
             #endif\n\
             #if defined(__clang__)\n\
             #pragma STDC FP_CONTRACT OFF\n\
             #endif\n\n",
        );
        self.tables(&mut c);
        self.helpers(&mut c);
        self.init_fns(&mut c);
        for f in self.ir.functions() {
            self.function(&mut c, f);
        }
        self.dispatchers(&mut c);
        self.masks_and_schedules(&mut c);
        self.names_and_layout(&mut c);
        self.params_fns(&mut c);
        self.inputs_fns(&mut c);
        c
    }

    /// `static const T name[n] = { … };` with the items wrapped.
    fn table(&self, c: &mut String, ty: &str, name: &str, items: &[String]) {
        let _ = writeln!(c, "static const {ty} {name}[{}] = {{", items.len());
        let mut line = String::from("   ");
        for item in items {
            if line.len() + item.len() + 2 > 92 {
                let _ = writeln!(c, "{line}");
                line = String::from("   ");
            }
            let _ = write!(line, " {item},");
        }
        if line.trim().is_empty() {
            c.push_str("};\n\n");
        } else {
            let _ = writeln!(c, "{line}\n}};\n");
        }
    }

    fn spans(&self, items: impl Iterator<Item = (String, usize, usize)>) -> Vec<String> {
        items
            .map(|(n, o, l)| format!("{{{}, {o}u, {l}u}}", c_string(&n)))
            .collect()
    }

    fn tables(&self, c: &mut String) {
        let lf = self.lf;
        let spec = &lf.spec;
        let span = self.item("span");
        let names: Vec<String> = spec
            .state_element_names()
            .iter()
            .map(|n| c_string(n))
            .collect();
        self.table(c, "char *const", &self.item("state_names"), &names);
        let rows: Vec<String> = lf.rows.iter().map(|r| c_string(&r.name)).collect();
        self.table(c, "char *const", &self.item("row_names"), &rows);
        let blocks = self.spans(
            spec.states
                .iter()
                .map(|s| (s.name.clone(), s.offset, s.len())),
        );
        self.table(c, &span, &self.item("blocks"), &blocks);
        let meas = self.spans(
            self.ir
                .measurements
                .iter()
                .map(|m| (m.name.clone(), m.first_row, m.rows)),
        );
        self.table(c, &span, &self.item("measurements"), &meas);
        if !spec.inputs.is_empty() {
            let offsets = spec.input_offsets();
            let inputs = self.spans(
                spec.inputs
                    .iter()
                    .zip(&offsets)
                    .map(|(u, &o)| (u.name.clone(), o, u.ty.len())),
            );
            self.table(c, &span, &self.item("input_spans"), &inputs);
        }
        if !self.ir.renormalize.is_empty() {
            let quats = self.spans(self.ir.renormalize.iter().map(|&(o, l)| {
                let name = spec
                    .states
                    .iter()
                    .find(|s| s.offset == o)
                    .map_or_else(String::new, |s| s.name.clone());
                (name, o, l)
            }));
            self.table(c, &span, &self.item("quaternions"), &quats);
        }
        let cov_rows: Vec<String> = lf
            .covariance
            .entries
            .iter()
            .map(|&(i, _)| format!("{i}u"))
            .collect();
        let cov_cols: Vec<String> = lf
            .covariance
            .entries
            .iter()
            .map(|&(_, j)| format!("{j}u"))
            .collect();
        c.push_str("/* Row and column of each packed covariance slot (row <= column). */\n");
        self.table(c, "uint16_t", &self.item("cov_row"), &cov_rows);
        self.table(c, "uint16_t", &self.item("cov_col"), &cov_cols);
        if let (Some(ends), true) = (&self.ir.row_end, self.uses_masked_correction()) {
            c.push_str(
                "/* Every stored row of P is a run of columns from the diagonal: its end. */\n",
            );
            let ends: Vec<String> = ends.iter().map(|e| format!("{e}u")).collect();
            self.table(c, "uint16_t", &self.item("row_end"), &ends);
        }
        let fields: Vec<String> = self.fields.iter().map(|f| c_string(&f.name)).collect();
        self.table(c, "char *const", &self.item("param_names"), &fields);
    }

    fn uses_masked_correction(&self) -> bool {
        fn any(list: &[Stmt]) -> bool {
            list.iter().any(|s| {
                matches!(s, Stmt::MaskedCorrection { .. }) || s.nested().into_iter().any(any)
            })
        }
        self.ir.functions().any(|f| any(&f.body))
    }

    fn helpers(&self, c: &mut String) {
        let (filter, s) = (self.item("filter"), self.scalar());
        let words = self.constant("n_state_words");
        let _ = write!(
            c,
            "/* Bit i of a mask. */\n\
             static inline bool {bit}(const uint64_t *words, uint32_t i)\n{{\n    \
             return ((words[i / 64u] >> (i % 64u)) & 1u) != 0u;\n}}\n\n\
             /* Sets or clears bit i of a mask. */\n\
             static inline void {set_bit}(uint64_t *words, uint32_t i, bool on)\n{{\n    \
             const uint64_t b = (uint64_t)1u << (i % 64u);\n    \
             if (on) {{\n        words[i / 64u] |= b;\n    }} else {{\n        words[i / 64u] &= ~b;\n    }}\n}}\n\n\
             /* Whether some state is inhibited. */\n\
             static inline bool {inhibiting}(const {filter} *f)\n{{\n    \
             uint32_t w;\n    \
             for (w = 0u; w < {words}; w++) {{\n        if (f->inhibit[w] != 0u) {{\n            return true;\n        }}\n    }}\n    \
             return false;\n}}\n\n",
            bit = self.item("bit"),
            set_bit = self.item("set_bit"),
            inhibiting = self.item("inhibiting"),
        );
        if !self.ir.renormalize.is_empty() {
            let (sqrt, zero, one) = match self.opts.precision {
                Precision::F32 => ("sqrtf", "0.0f", "1.0f"),
                Precision::F64 => ("sqrt", "0.0", "1.0"),
            };
            let _ = write!(
                c,
                "/*\n * e <- e / sqrt(sum of e^2) for each quaternion block of x, the sum from the first\n \
                 * element on; a zero or non-finite norm leaves the block as it is\n \
                 * (estimator_core::correct::renormalize, the same operations in the same order).\n */\n\
                 static void {name}({s} *x)\n{{\n    \
                 uint32_t b;\n    \
                 for (b = 0u; b < {n}; b++) {{\n        \
                 const uint32_t offset = {quats}[b].offset;\n        \
                 const uint32_t len = {quats}[b].len;\n        \
                 {s} sum;\n        {s} norm;\n        {s} inv;\n        uint32_t i;\n        \
                 if (len == 0u) {{\n            continue;\n        }}\n        \
                 sum = x[offset] * x[offset];\n        \
                 for (i = 1u; i < len; i++) {{\n            sum = sum + x[offset + i] * x[offset + i];\n        }}\n        \
                 norm = {sqrt}(sum);\n        \
                 inv = (norm > {zero} && isfinite(norm)) ? {one} / norm : {one};\n        \
                 for (i = 0u; i < len; i++) {{\n            x[offset + i] = x[offset + i] * inv;\n        }}\n    }}\n}}\n\n",
                name = self.item("renormalize_blocks"),
                n = self.constant("n_quaternions"),
                quats = self.item("quaternions"),
            );
        }
        if self.uses_masked_correction() {
            self.correct_masked(c);
        }
        let _ = write!(
            c,
            "/* Whether two C strings are equal. */\n\
             static bool {}(const char *a, const char *b)\n{{\n    \
             while (*a != '\\0' && *a == *b) {{\n        a++;\n        b++;\n    }}\n    \
             return *a == *b;\n}}\n\n",
            self.item("name_eq")
        );
    }

    /// `estimator_core::correct::correct_masked` in C, the same operations in the same
    /// order.
    fn correct_masked(&self, c: &mut String) {
        let (filter, s) = (self.item("filter"), self.scalar());
        let (n, ncov) = (self.constant("n_states"), self.constant("n_cov"));
        let bit = self.item("bit");
        let _ = write!(
            c,
            "/*\n * x += m.u (nu/s) (m: the states not inhibited), k = u/s, P -= u k^T on the stored\n \
             * triangle except the inhibited x inhibited block, then every quaternion block\n \
             * renormalised: estimator_core::correct::correct_masked, the same operations in the\n \
             * same order. u is P H^T in full, one entry per state.\n */\n\
             static void {name}({filter} *f, const {s} *u, {s} nu_over_s, {s} inv_s)\n{{\n    \
             {s} k[{n}];\n    uint32_t i;\n    \
             for (i = 0u; i < {n}; i++) {{\n        if (!{bit}(f->inhibit, i)) {{\n            f->x[i] = f->x[i] + u[i] * nu_over_s;\n        }}\n    }}\n    \
             for (i = 0u; i < {n}; i++) {{\n        k[i] = u[i] * inv_s;\n    }}\n",
            name = self.item("correct_masked"),
        );
        let masked = format!(
            "uint32_t slot;\n\
             for (slot = 0u; slot < {ncov}; slot++) {{\n    \
             const uint32_t r = {rows}[slot];\n    \
             const uint32_t col = {cols}[slot];\n    \
             if ({bit}(f->inhibit, r) && {bit}(f->inhibit, col)) {{\n        continue;\n    }}\n    \
             f->p[slot] = f->p[slot] - u[r] * k[col];\n}}\n",
            rows = self.item("cov_row"),
            cols = self.item("cov_col"),
        );
        let indent = |text: &str, by: &str| -> String {
            text.lines().map(|l| format!("{by}{l}\n")).collect()
        };
        if self.ir.row_end.is_some() {
            let contiguous = format!(
                "uint32_t slot = 0u;\n\
                 for (i = 0u; i < {n}; i++) {{\n    \
                 uint32_t col;\n    \
                 for (col = i; col < {ends}[i]; col++) {{\n        \
                 f->p[slot] = f->p[slot] - u[i] * k[col];\n        slot++;\n    }}\n}}\n",
                ends = self.item("row_end"),
            );
            let _ = write!(
                c,
                "    if (!{}(f)) {{\n{}    }} else {{\n{}    }}\n",
                self.item("inhibiting"),
                indent(&contiguous, "        "),
                indent(&masked, "        ")
            );
        } else {
            let _ = write!(c, "    {{\n{}    }}\n", indent(&masked, "        "));
        }
        if !self.ir.renormalize.is_empty() {
            let _ = writeln!(c, "    {}(f->x);", self.item("renormalize_blocks"));
        }
        c.push_str("}\n\n");
    }

    fn init_fns(&self, c: &mut String) {
        let spec = &self.lf.spec;
        let _ = writeln!(
            c,
            "void {}({} *params)\n{{",
            self.item("params_default"),
            self.item("params")
        );
        for field in &self.fields {
            if field.scalar {
                let _ = writeln!(
                    c,
                    "    params->{} = {};",
                    field.name,
                    self.lit(field.defaults[0])
                );
            } else {
                for (i, &v) in field.defaults.iter().enumerate() {
                    let _ = writeln!(c, "    params->{}[{i}] = {};", field.name, self.lit(v));
                }
            }
        }
        c.push_str("}\n\n");
        let _ = writeln!(
            c,
            "void {}({} *f)\n{{",
            self.item("init"),
            self.item("filter")
        );
        let _ = writeln!(c, "    uint32_t k;");
        for (i, &v) in spec.initial_state().iter().enumerate() {
            let _ = writeln!(c, "    f->x[{i}] = {};", self.lit(v));
        }
        let _ = writeln!(
            c,
            "    for (k = 0u; k < {}; k++) {{\n        f->p[k] = {};\n    }}",
            self.constant("n_cov"),
            self.lit(0.0)
        );
        let var = spec.initial_variance();
        for (k, &(i, j)) in self.lf.covariance.entries.iter().enumerate() {
            if i == j {
                let _ = writeln!(c, "    f->p[{k}] = {};", self.lit(var[i]));
            }
        }
        let _ = writeln!(c, "    {}(&f->params);", self.item("params_default"));
        if spec.process.prediction_limit.is_some() {
            let zero = self.lit(0.0);
            let _ = writeln!(
                c,
                "    f->since_accepted = {zero};\n    f->prediction_resets = {zero};"
            );
        }
        for w in 0..self.state_words() {
            let _ = writeln!(c, "    f->inhibit[{w}] = 0u;");
        }
        let rows = self.lf.rows.len();
        for w in 0..self.row_words() {
            let below = rows.saturating_sub(w * 64);
            let bits: u64 = if below >= 64 {
                u64::MAX
            } else {
                (1u64 << below) - 1
            };
            let _ = writeln!(c, "    f->rows[{w}] = UINT64_C(0x{bits:x});");
        }
        c.push_str("}\n\n");
    }

    fn function(&self, c: &mut String, f: &Function) {
        comment(c, "", &self.function_comment(f));
        let _ = writeln!(c, "{}\n{{", self.signature(f));
        let body = BodyPrinter::new(self.lf, self.ir, self.names, self.opts.precision, f).body();
        let mut unused = Vec::new();
        if let FunctionKind::Predict = f.kind {
            if !reads_dt(&f.body) {
                unused.push("dt");
            }
            if !f.reads_inputs {
                unused.push("inputs");
            }
        }
        if !body.contains("innovation") && !matches!(f.kind, FunctionKind::Predict) {
            unused.push("innovation");
        }
        for u in unused {
            let _ = writeln!(c, "    (void){u};");
        }
        c.push_str(&body);
        c.push_str("}\n\n");
    }

    fn dispatchers(&self, c: &mut String) {
        let lf = self.lf;
        let (s, filter, inputs) = (self.scalar(), self.item("filter"), self.item("inputs"));
        let (reject, innovation, row) = (
            self.item("reject"),
            self.item("innovation"),
            self.item("row"),
        );
        let disabled = self.names.reject(Reject::Disabled);
        let bit = self.item("bit");
        let _ = writeln!(
            c,
            "{reject} {}({filter} *f, {row} row, {s} y, const {inputs} *inputs, {innovation} *innovation)\n{{",
            self.item("update_row")
        );
        let any_inputs = self.ir.rows.iter().any(|f| f.reads_inputs);
        if !any_inputs {
            c.push_str("    (void)inputs;\n");
        }
        let _ = writeln!(
            c,
            "    if ((uint32_t)row >= {n} || !{bit}(f->rows, (uint32_t)row)) {{\n        return {disabled};\n    }}\n    switch (row) {{",
            n = self.constant("n_rows")
        );
        for r in &lf.rows {
            let f = &self.ir.rows[r.index];
            let pass = if f.reads_inputs { ", inputs" } else { "" };
            let _ = writeln!(
                c,
                "    case {}:\n        return {}(f, y{pass}, innovation);",
                self.names.row(lf, r.index),
                self.names.function(f)
            );
        }
        let _ = writeln!(c, "    default:\n        return {disabled};\n    }}\n}}\n");
        let _ = writeln!(
            c,
            "bool {}({filter} *f, uint32_t m, const {s} *y, uint32_t n, const {inputs} *inputs, {reject} *result, {innovation} *innovation)\n{{",
            self.item("update_measurement")
        );
        if !any_inputs {
            c.push_str("    (void)inputs;\n");
        }
        c.push_str("    switch (m) {\n");
        for (m, meas) in self.ir.measurements.iter().enumerate() {
            let rows = &lf.rows[meas.first_row..meas.first_row + meas.rows];
            let _ = writeln!(
                c,
                "    case {m}u:\n        if (n != {}u) {{\n            return false;\n        }}",
                meas.rows
            );
            match meas.vector {
                Some(v) => {
                    let f = &self.ir.vectors[v];
                    let pass = if f.reads_inputs { ", inputs" } else { "" };
                    let _ = writeln!(
                        c,
                        "        {}(f, y{pass}, result, innovation);",
                        self.names.function(f)
                    );
                }
                None => {
                    let f = &self.ir.rows[rows[0].index];
                    let pass = if f.reads_inputs { ", inputs" } else { "" };
                    let _ = writeln!(
                        c,
                        "        result[0] = {bit}(f->rows, {})\n            ? {}(f, y[0]{pass}, innovation)\n            : {disabled};",
                        self.names.row(lf, rows[0].index),
                        self.names.function(f)
                    );
                }
            }
            c.push_str("        return true;\n");
        }
        c.push_str("    default:\n        return false;\n    }\n}\n\n");
        let _ = writeln!(c, "void {}({filter} *f)\n{{", self.item("renormalize"));
        if self.ir.renormalize.is_empty() {
            c.push_str("    (void)f;\n");
        } else {
            let _ = writeln!(c, "    {}(f->x);", self.item("renormalize_blocks"));
        }
        c.push_str("}\n\n");
    }

    fn masks_and_schedules(&self, c: &mut String) {
        let (filter, row, schedule) =
            (self.item("filter"), self.item("row"), self.item("schedule"));
        let (n, nr) = (self.constant("n_states"), self.constant("n_rows"));
        let (bit, set_bit) = (self.item("bit"), self.item("set_bit"));
        let words = self.constant("n_row_words");
        let _ = write!(
            c,
            "void {set_inhibited}({filter} *f, uint32_t i, bool on)\n{{\n    \
             if (i < {n}) {{\n        {set_bit}(f->inhibit, i, on);\n    }}\n}}\n\n\
             bool {is_inhibited}(const {filter} *f, uint32_t i)\n{{\n    \
             return i < {n} && {bit}(f->inhibit, i);\n}}\n\n\
             void {set_row}({filter} *f, {row} row, bool on)\n{{\n    \
             if ((uint32_t)row < {nr}) {{\n        {set_bit}(f->rows, (uint32_t)row, on);\n    }}\n}}\n\n\
             bool {row_on}(const {filter} *f, {row} row)\n{{\n    \
             return (uint32_t)row < {nr} && {bit}(f->rows, (uint32_t)row);\n}}\n\n\
             void {sched_default}({schedule} *schedule)\n{{\n    \
             uint32_t r;\n    \
             for (r = 0u; r < {nr}; r++) {{\n        schedule->every[r] = 1u;\n        schedule->phase[r] = 0u;\n    }}\n}}\n\n\
             bool {is_due}(const {schedule} *schedule, {row} row, uint64_t tick)\n{{\n    \
             const uint32_t r = (uint32_t)row;\n    \
             if (r >= {nr} || schedule->every[r] == 0u) {{\n        return false;\n    }}\n    \
             return (tick + (uint64_t)schedule->phase[r]) % (uint64_t)schedule->every[r] == 0u;\n}}\n\n\
             void {due}(const {schedule} *schedule, uint64_t tick, uint64_t rows[{words}])\n{{\n    \
             uint32_t r;\n    \
             for (r = 0u; r < {words}; r++) {{\n        rows[r] = 0u;\n    }}\n    \
             for (r = 0u; r < {nr}; r++) {{\n        {set_bit}(rows, r, {is_due}(schedule, ({row})r, tick));\n    }}\n}}\n\n",
            set_inhibited = self.item("set_inhibited"),
            is_inhibited = self.item("is_inhibited"),
            set_row = self.item("set_row_enabled"),
            row_on = self.item("row_enabled"),
            sched_default = self.item("schedule_default"),
            is_due = self.item("schedule_is_due"),
            due = self.item("schedule_due"),
        );
    }

    /// `const T *name(uint32_t k)`: entry k of a table of `len` entries, null past it.
    fn lookup(
        &self,
        c: &mut String,
        ty: &str,
        name: &str,
        table: &str,
        len: usize,
        by_value: bool,
    ) {
        let _ = writeln!(c, "{ty}{}(uint32_t k)\n{{", self.item(name));
        if len == 0 {
            c.push_str("    (void)k;\n    return 0;\n}\n\n");
            return;
        }
        let amp = if by_value { "" } else { "&" };
        let _ = writeln!(
            c,
            "    return k < {len}u ? {amp}{}[k] : 0;\n}}\n",
            self.item(table)
        );
    }

    fn names_and_layout(&self, c: &mut String) {
        let lf = self.lf;
        let span = format!("const {} *", self.item("span"));
        self.lookup(
            c,
            "const char *",
            "state_name",
            "state_names",
            lf.spec.state_len(),
            true,
        );
        self.lookup(
            c,
            "const char *",
            "row_name",
            "row_names",
            lf.rows.len(),
            true,
        );
        self.lookup(c, &span, "block", "blocks", lf.spec.states.len(), false);
        self.lookup(
            c,
            &span,
            "measurement",
            "measurements",
            self.ir.measurements.len(),
            false,
        );
        self.lookup(
            c,
            &span,
            "input",
            "input_spans",
            lf.spec.inputs.len(),
            false,
        );
        self.lookup(
            c,
            &span,
            "quaternion",
            "quaternions",
            self.ir.renormalize.len(),
            false,
        );
        let (s, filter) = (self.scalar(), self.item("filter"));
        let _ = write!(
            c,
            "int32_t {slot}(uint32_t i, uint32_t j)\n{{\n    \
             const uint32_t a = i <= j ? i : j;\n    \
             const uint32_t b = i <= j ? j : i;\n    \
             uint32_t k;\n    \
             for (k = 0u; k < {ncov}; k++) {{\n        \
             if ({rows}[k] == a && {cols}[k] == b) {{\n            return (int32_t)k;\n        }}\n    }}\n    \
             return -1;\n}}\n\n\
             {s} {get}(const {filter} *f, uint32_t i, uint32_t j)\n{{\n    \
             const int32_t k = {slot}(i, j);\n    \
             return k < 0 ? {zero} : f->p[k];\n}}\n\n",
            slot = self.item("cov_slot"),
            get = self.item("cov_get"),
            ncov = self.constant("n_cov"),
            rows = self.item("cov_row"),
            cols = self.item("cov_col"),
            zero = self.lit(0.0),
        );
    }

    fn params_fns(&self, c: &mut String) {
        let (s, params) = (self.scalar(), self.item("params"));
        self.lookup(
            c,
            "const char *",
            "param_name",
            "param_names",
            self.fields.len(),
            true,
        );
        let _ = writeln!(
            c,
            "{s} *{}({params} *params, uint32_t k, uint32_t *len)\n{{\n    {s} *value = 0;\n    uint32_t n = 0u;\n    switch (k) {{",
            self.item("param_at")
        );
        for (k, field) in self.fields.iter().enumerate() {
            let value = if field.scalar {
                format!("&params->{}", field.name)
            } else {
                format!("params->{}", field.name)
            };
            let _ = writeln!(
                c,
                "    case {k}u:\n        value = {value};\n        n = {}u;\n        break;",
                field.len
            );
        }
        c.push_str(
            "    default:\n        break;\n    }\n    if (len) {\n        *len = n;\n    }\n    return value;\n}\n\n",
        );
        let _ = write!(
            c,
            "{s} *{param}({params} *params, const char *name, uint32_t *len)\n{{\n    \
             uint32_t k;\n    \
             for (k = 0u; k < {n}; k++) {{\n        \
             if ({eq}({names}[k], name)) {{\n            return {at}(params, k, len);\n        }}\n    }}\n    \
             if (len) {{\n        *len = 0u;\n    }}\n    return 0;\n}}\n\n",
            param = self.item("param"),
            n = self.constant("n_fields"),
            eq = self.item("name_eq"),
            names = self.item("param_names"),
            at = self.item("param_at"),
        );
        let model: Vec<String> = self
            .lf
            .spec
            .params
            .iter()
            .enumerate()
            .filter(|(k, _)| !self.lf.is_fixed(*k))
            .flat_map(|(_, p)| {
                if p.ty == Type::Scalar {
                    vec![p.name.clone()]
                } else {
                    (0..p.ty.len())
                        .map(|i| format!("{}[{i}]", p.name))
                        .collect()
                }
            })
            .collect();
        let _ = writeln!(
            c,
            "void {}(const {params} *params, {s} *v)\n{{",
            self.item("params_model")
        );
        if model.is_empty() {
            c.push_str("    (void)params;\n    (void)v;\n");
        }
        for (k, m) in model.iter().enumerate() {
            let _ = writeln!(c, "    v[{k}] = params->{m};");
        }
        c.push_str("}\n\n");
        let _ = writeln!(
            c,
            "void {}({params} *params, const {s} *v)\n{{",
            self.item("params_set_model")
        );
        if model.is_empty() {
            c.push_str("    (void)params;\n    (void)v;\n");
        }
        for (k, m) in model.iter().enumerate() {
            let _ = writeln!(c, "    params->{m} = v[{k}];");
        }
        c.push_str("}\n\n");
    }

    fn inputs_fns(&self, c: &mut String) {
        let (s, inputs) = (self.scalar(), self.item("inputs"));
        let spec = &self.lf.spec;
        let flat: Vec<String> = spec
            .inputs
            .iter()
            .flat_map(|u| {
                if u.ty == Type::Scalar {
                    vec![u.name.clone()]
                } else {
                    (0..u.ty.len())
                        .map(|i| format!("{}[{i}]", u.name))
                        .collect()
                }
            })
            .collect();
        let _ = writeln!(
            c,
            "void {}({inputs} *inputs, const {s} *v)\n{{",
            self.item("inputs_from_flat")
        );
        if flat.is_empty() {
            let _ = writeln!(c, "    (void)v;\n    inputs->unused = {};", self.lit(0.0));
        }
        for (k, m) in flat.iter().enumerate() {
            let _ = writeln!(c, "    inputs->{m} = v[{k}];");
        }
        c.push_str("}\n\n");
        let _ = writeln!(
            c,
            "void {}(const {inputs} *inputs, {s} *v)\n{{",
            self.item("inputs_flat")
        );
        if flat.is_empty() {
            c.push_str("    (void)inputs;\n    (void)v;\n");
        }
        for (k, m) in flat.iter().enumerate() {
            let _ = writeln!(c, "    v[{k}] = inputs->{m};");
        }
        c.push_str("}\n");
    }
}

/// Whether a statement list reads the period.
fn reads_dt(list: &[Stmt]) -> bool {
    list.iter().any(|s| match s {
        Stmt::Let {
            rhs: Rhs::Load(Place::Dt),
            ..
        } => true,
        other => other.nested().into_iter().any(reads_dt),
    })
}
