//! Field-by-name writes into a generated `Params` struct, without knowing its fields at
//! compile time.
//!
//! The generated `Params` has one named field per spec parameter, per process-noise block
//! (`q_<block>`), per measurement (`r_<measurement>`, `gate_<measurement>`), and only the
//! spec's parameters have a flat setter (`set_model`). Tests that are generic over every
//! spec (via `generated::for_each_filter!`) still need to randomise the noises, so this
//! module learns where each field lives: every field of a generated `Params` is a `Scalar`
//! or an array of `Scalar` (the emitter's contract), so the struct is a sequence of
//! `Scalar` slots; writing a distinct sentinel into each slot in turn and reading the
//! struct's `Debug` text back tells which field element the slot is.

use std::fmt::Debug;
use std::marker::PhantomData;
use std::mem::{align_of, size_of};

/// The scalar types of the generated code.
pub trait ProbeScalar: Copy + Debug + PartialEq + 'static {
    fn from_f64(v: f64) -> Self;
    fn to_f64(self) -> f64;
}

impl ProbeScalar for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
    fn to_f64(self) -> f64 {
        self
    }
}

impl ProbeScalar for f32 {
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

/// Parses the `Debug` text of a struct whose fields are numbers or arrays of numbers:
/// `Name { a: 1.0, b: [2.0, inf] }` → `[("a", [1.0]), ("b", [2.0, inf])]`.
pub fn parse_debug_struct(text: &str) -> Result<Vec<(String, Vec<f64>)>, String> {
    let open = text
        .find('{')
        .ok_or_else(|| format!("no '{{' in {text:?}"))?;
    let close = text
        .rfind('}')
        .ok_or_else(|| format!("no '}}' in {text:?}"))?;
    let body = text.get(open + 1..close).unwrap_or("").trim();
    let mut fields = Vec::new();
    let mut rest = body;
    while !rest.is_empty() {
        let colon = rest
            .find(':')
            .ok_or_else(|| format!("field without ':' in {rest:?}"))?;
        let name = rest[..colon].trim().to_owned();
        let after = rest[colon + 1..].trim_start();
        let (values, tail) = if let Some(inner) = after.strip_prefix('[') {
            let end = inner
                .find(']')
                .ok_or_else(|| format!("unclosed array in {after:?}"))?;
            let values = inner[..end]
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(parse_number)
                .collect::<Result<Vec<_>, _>>()?;
            (values, &inner[end + 1..])
        } else {
            let end = after.find(',').unwrap_or(after.len());
            (vec![parse_number(after[..end].trim())?], &after[end..])
        };
        fields.push((name, values));
        rest = tail.trim_start().trim_start_matches(',').trim_start();
    }
    Ok(fields)
}

fn parse_number(s: &str) -> Result<f64, String> {
    s.parse::<f64>().map_err(|e| format!("{s:?}: {e}"))
}

/// Where each field element of a `P` (a struct of `S` slots) lives.
#[derive(Clone, Debug)]
pub struct ParamsLayout<P, S> {
    /// Field name → slot of each element.
    fields: Vec<(String, Vec<usize>)>,
    slots: usize,
    _types: PhantomData<fn() -> (P, S)>,
}

impl<P: Copy + Debug, S: ProbeScalar> ParamsLayout<P, S> {
    /// Learns the layout of `P` from `value` (any value: every slot is probed on a copy).
    ///
    /// # Safety
    /// Every field of `P` must be an `S` or an array of `S`, and its derived `Debug` must
    /// print every field (the emitter's `Params`). The probe then checks that `P` has
    /// exactly as many `S` slots as `Debug` shows values, with the alignment of `S`, so
    /// every `S`-aligned slot is one whole field element and any `S` written there is a
    /// valid value of that element.
    pub unsafe fn probe(value: &P) -> Result<Self, String> {
        let base = parse_debug_struct(&format!("{value:?}"))?;
        let slots: usize = base.iter().map(|(_, v)| v.len()).sum();
        if size_of::<P>() != slots * size_of::<S>() || align_of::<P>() != align_of::<S>() {
            return Err(format!(
                "{}: {} bytes, align {}, but Debug shows {slots} scalars of {} bytes",
                std::any::type_name::<P>(),
                size_of::<P>(),
                align_of::<P>(),
                size_of::<S>()
            ));
        }
        let mut fields: Vec<(String, Vec<Option<usize>>)> = base
            .iter()
            .map(|(name, v)| (name.clone(), vec![None; v.len()]))
            .collect();
        for slot in 0..slots {
            // Exactly representable in f32 and f64, and unlike any default of a spec.
            let sentinel = 1_048_576.5 + slot as f64;
            let mut probe = *value;
            // SAFETY: `slot < slots` and `P` is `slots` contiguous, `S`-aligned `S` values
            // (checked above, and the caller's contract), so this writes one whole element.
            unsafe {
                (&mut probe as *mut P)
                    .cast::<S>()
                    .add(slot)
                    .write(S::from_f64(sentinel));
            }
            let seen = parse_debug_struct(&format!("{probe:?}"))?;
            let mut hits = Vec::new();
            for (f, (_, values)) in seen.iter().enumerate() {
                for (e, v) in values.iter().enumerate() {
                    if *v == sentinel {
                        hits.push((f, e));
                    }
                }
            }
            match hits.as_slice() {
                [(f, e)] => match fields.get_mut(*f).and_then(|(_, s)| s.get_mut(*e)) {
                    Some(cell) => *cell = Some(slot),
                    None => return Err(format!("slot {slot}: field {f}[{e}] out of range")),
                },
                _ => return Err(format!("slot {slot} shows up as {hits:?}")),
            }
        }
        let fields = fields
            .into_iter()
            .map(|(name, s)| {
                let found: Option<Vec<usize>> = s.into_iter().collect();
                found
                    .map(|f| (name.clone(), f))
                    .ok_or_else(|| format!("field {name}: an element was never probed"))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ParamsLayout {
            fields,
            slots,
            _types: PhantomData,
        })
    }

    /// The field names, in declaration order.
    pub fn field_names(&self) -> impl Iterator<Item = &str> {
        self.fields.iter().map(|(n, _)| n.as_str())
    }

    fn slots_of(&self, field: &str) -> Result<&[usize], String> {
        self.fields
            .iter()
            .find(|(n, _)| n == field)
            .map(|(_, s)| s.as_slice())
            .ok_or_else(|| format!("no field {field}"))
    }

    /// The elements of `field` in `value`.
    pub fn get(&self, value: &P, field: &str) -> Result<Vec<f64>, String> {
        let slots = self.slots_of(field)?;
        let ptr = (value as *const P).cast::<S>();
        Ok(slots
            .iter()
            .filter(|&&s| s < self.slots)
            // SAFETY: a layout only exists for a `P` that `probe` verified to be `slots`
            // `S` values, and `s < slots`.
            .map(|&s| unsafe { ptr.add(s).read() }.to_f64())
            .collect())
    }

    /// Sets the elements of `field` in `value` (rounded to `S`).
    pub fn set(&self, value: &mut P, field: &str, values: &[f64]) -> Result<(), String> {
        let slots = self.slots_of(field)?;
        if slots.len() != values.len() {
            return Err(format!(
                "{field} has {} elements, got {}",
                slots.len(),
                values.len()
            ));
        }
        let ptr = (value as *mut P).cast::<S>();
        for (&s, &v) in slots.iter().zip(values) {
            if s < self.slots {
                // SAFETY: as in `get`.
                unsafe { ptr.add(s).write(S::from_f64(v)) };
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug)]
    #[allow(dead_code)]
    struct Sample {
        g0: f32,
        m: [f32; 3],
        gate: f32,
    }

    #[test]
    fn parses_debug_text() {
        let s = Sample {
            g0: 9.81,
            m: [1.0, -0.0, 1e-8],
            gate: f32::INFINITY,
        };
        let fields = parse_debug_struct(&format!("{s:?}")).expect("parses");
        let names: Vec<&str> = fields.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["g0", "m", "gate"]);
        // Debug prints the shortest text that round-trips in f32: `1e-8`.
        assert_eq!(fields[1].1, vec![1.0, -0.0, 1e-8]);
        assert_eq!(fields[2].1, vec![f64::INFINITY]);
    }

    #[test]
    fn probed_layout_reads_and_writes_fields() {
        let mut s = Sample {
            g0: 9.81,
            m: [1.0, 2.0, 3.0],
            gate: f32::INFINITY,
        };
        // SAFETY: `Sample` holds f32 fields and arrays only.
        let layout = unsafe { ParamsLayout::<Sample, f32>::probe(&s) }.expect("probes");
        assert_eq!(layout.get(&s, "m").expect("m"), vec![1.0, 2.0, 3.0]);
        layout.set(&mut s, "m", &[4.0, 5.0, 6.0]).expect("set m");
        layout.set(&mut s, "gate", &[16.0]).expect("set gate");
        assert_eq!(s.m, [4.0, 5.0, 6.0]);
        assert_eq!(s.gate, 16.0);
        assert_eq!(s.g0, 9.81);
        assert!(layout.set(&mut s, "m", &[1.0]).is_err());
        assert!(layout.set(&mut s, "nope", &[1.0]).is_err());
    }
}
