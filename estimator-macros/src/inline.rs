//! `estimator! { … }`: the spec text of the macro's input, its module, and the way back
//! from a diagnostic's byte offsets to the input token it is about.
//!
//! The spec is read as the user wrote it, comments and layout included: the text of the
//! macro call (`Span::source_text` of the call site) between its outer delimiters, when
//! it lexes to exactly the input's tokens. When it does not (the macro called by another
//! macro, which passes tokens from elsewhere) or the compiler has no text, the input's
//! tokens printed are the spec. Either way, the text lexed by proc-macro2 and the input
//! flatten to the same entries ([`tokens::flatten`]), so a diagnostic's byte offset in
//! the text is an entry, and the input's entry of the same index is the token it is at.

use proc_macro2::{Span, TokenStream, TokenTree};

use crate::pipeline::{self, Compiled};
use crate::report;
use crate::tokens::{self, Shape};

/// The name of an inline spec in its diagnostics and in the module's header comment.
const SPEC_NAME: &str = "estimator! { … }";

const EXPECTED_SPEC: &str = "expected a spec: `estimator! { estimator name; period dt = …; \
                             state …; measurement …; }` (see docs/spec-language.md)";

/// The expansion of `estimator! { input }`.
pub fn expand(input: TokenStream) -> TokenStream {
    if input.is_empty() {
        return report::error(Span::call_site(), Span::call_site(), EXPECTED_SPEC);
    }
    let call_text = Span::call_site().source_text();
    let printed = input.to_string();
    let (shapes, spans): (Vec<Shape>, Vec<Span>) = tokens::flatten(input).into_iter().unzip();
    let result = pipeline::in_fallback(|| {
        let spec = SpecText::of(call_text.as_deref(), &printed, &shapes);
        let compiled = pipeline::compile_str(SPEC_NAME, &spec.text, SPEC_NAME);
        (spec, compiled)
    });
    let (spec, compiled) = match result {
        Ok(done) => done,
        Err(internal) => return report::error(Span::call_site(), Span::call_site(), &internal),
    };
    match compiled {
        Compiled::Module(module) => report::module(&module, None),
        Compiled::Invalid(diagnostics) => {
            let locate = |start: usize, end: usize| spec.locate(&spans, start, end);
            report::inline_errors(&diagnostics, &spec.text, locate)
        }
        Compiled::Refused(message) => report::error(Span::call_site(), Span::call_site(), &message),
    }
}

/// The spec's text and, when it lexes to the input's tokens, each input entry's byte
/// range in it.
struct SpecText {
    text: String,
    ranges: Option<Vec<std::ops::Range<usize>>>,
}

impl SpecText {
    /// The text as written (from `call_text`, the macro call) if it matches the input's
    /// `shapes`, else the `printed` tokens. Call it with proc-macro2 in fallback mode.
    fn of(call_text: Option<&str>, printed: &str, shapes: &[Shape]) -> SpecText {
        let written = call_text.and_then(between_delimiters);
        for text in written.into_iter().chain([printed.to_owned()]) {
            let Some(entries) = tokens::lex(&text) else {
                continue;
            };
            let (lexed, ranges): (Vec<Shape>, Vec<_>) = entries.into_iter().unzip();
            if lexed == shapes {
                return SpecText {
                    text,
                    ranges: Some(ranges),
                };
            }
        }
        SpecText {
            text: printed.to_owned(),
            ranges: None,
        }
    }

    /// The input spans from the entry at byte `start` of the text to the one at `end`;
    /// the whole macro call when the text could not be matched to the input.
    fn locate(&self, spans: &[Span], start: usize, end: usize) -> (Span, Span) {
        let whole = (Span::call_site(), Span::call_site());
        let Some(ranges) = &self.ranges else {
            return whole;
        };
        match tokens::covering(ranges, start, end) {
            Some((first, last)) => match (spans.get(first), spans.get(last)) {
                (Some(&a), Some(&b)) => (a, b),
                _ => whole,
            },
            None => whole,
        }
    }
}

/// The text inside the outer delimiters of a macro call's text (`path! { … }`, maybe
/// with its `;`), if it lexes and has a delimited group.
fn between_delimiters(call_text: &str) -> Option<String> {
    let stream: TokenStream = call_text.parse().ok()?;
    let group = stream
        .into_iter()
        .filter_map(|t| match t {
            TokenTree::Group(g) => Some(g),
            _ => None,
        })
        .last()?;
    let start = group.span_open().byte_range().end;
    let end = group.span_close().byte_range().start;
    call_text.get(start..end).map(str::to_owned)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shapes(text: &str) -> Vec<Shape> {
        tokens::lex(text)
            .unwrap()
            .into_iter()
            .map(|(s, _)| s)
            .collect()
    }

    #[test]
    fn the_text_as_written_is_preferred() {
        let call = "estimator! {\n    estimator e; // the name\n}";
        let spec = SpecText::of(Some(call), "estimator e ;", &shapes("estimator e;"));
        assert_eq!(spec.text, "\n    estimator e; // the name\n");
        assert_eq!(spec.ranges.unwrap(), [5..14, 15..16, 16..17]);
    }

    #[test]
    fn the_printed_tokens_when_the_call_text_is_not_the_input() {
        // `macro_rules! m { ($($t:tt)*) => { estimator! { $($t)* } } }`
        let spec = SpecText::of(
            Some("estimator! { $($t)* }"),
            "estimator e ;",
            &shapes("estimator e;"),
        );
        assert_eq!(spec.text, "estimator e ;");
        assert!(spec.ranges.is_some());
        let none = SpecText::of(None, "estimator e ;", &shapes("estimator e;"));
        assert_eq!(none.text, "estimator e ;");
    }

    #[test]
    fn calls_with_any_delimiter() {
        assert_eq!(between_delimiters("m!(a b)").as_deref(), Some("a b"));
        assert_eq!(between_delimiters("crate::m![ x ]").as_deref(), Some(" x "));
        assert_eq!(between_delimiters("m!(a);").as_deref(), Some("a"));
        assert_eq!(between_delimiters("m! x"), None);
        assert_eq!(between_delimiters("\"unterminated"), None);
    }
}
