//! What the macros expand to: the generated module, or one `compile_error!` per
//! diagnostic, worded as `estc check` words it.

use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

use estimator_spec::{Diagnostic, Diagnostics};

use crate::pipeline::Module;

/// `pub mod <estimator name> { <generated items> }`, with the spec's doc and the lints
/// generated code does not follow allowed (unused items among them: a crate may use a
/// few functions of many); `tracked`, the absolute path of a spec file,
/// is included as bytes so that the crate is rebuilt when the file changes.
pub fn module(module: &Module, tracked: Option<&str>) -> TokenStream {
    let items: TokenStream = match module.items.parse() {
        Ok(items) => items,
        Err(e) => return internal(&format!("the generated module does not lex: {e}")),
    };
    let name: Ident = match syn::parse_str(&module.name) {
        Ok(name) => name,
        Err(e) => return internal(&format!("the estimator's name is not an identifier: {e}")),
    };
    let doc = if module.doc.is_empty() {
        format!(
            "The Kalman filter `{}`, generated from its spec.",
            module.name
        )
    } else {
        module.doc.clone()
    };
    let tracked = tracked.map(|path| {
        quote!(
            const _: &[u8] = ::core::include_bytes!(#path);
        )
    });
    quote! {
        #[doc = #doc]
        #[allow(non_snake_case, dead_code, missing_docs, clippy::all, clippy::pedantic)]
        pub mod #name {
            #tracked
            #items
        }
    }
}

fn internal(what: &str) -> TokenStream {
    let message = format!("internal error of the estimator compiler: {what}");
    error(Span::call_site(), Span::call_site(), &message)
}

/// `compile_error!(message)` reported from the token at `start` to the one at `end`
/// (the compiler joins the spans of the macro path and its argument).
pub fn error(start: Span, end: Span, message: &str) -> TokenStream {
    let (a, b) = (Ident::new("start", start), Ident::new("end", end));
    syn::Error::new_spanned(quote!(#a #b), message).to_compile_error()
}

/// One `compile_error!` per diagnostic of an inline spec whose text is `text`, at the
/// input tokens `locate(start, end)` gives for a byte span of the text (diagnostics
/// about no place: at the whole macro call).
pub fn inline_errors(
    diagnostics: &Diagnostics,
    text: &str,
    locate: impl Fn(usize, usize) -> (Span, Span),
) -> TokenStream {
    let mut out = TokenStream::new();
    for d in diagnostics.diagnostics() {
        let (start, end) = match d.span {
            Some(s) => locate(s.start, s.end),
            None => (Span::call_site(), Span::call_site()),
        };
        let places: Vec<String> = d
            .secondary
            .iter()
            .map(|(s, label)| secondary(text, locate(s.start, s.end).0, s, label))
            .collect();
        out.extend(error(start, end, &inline_message(d, &places)));
    }
    out
}

/// A diagnostic's message, then its label, its secondary labels (already placed) and its
/// notes, one a line.
fn inline_message(d: &Diagnostic, places: &[String]) -> String {
    let mut message = d.message.clone();
    let lines = [d.label.as_str()]
        .into_iter()
        .filter(|l| !l.is_empty())
        .chain(places.iter().map(String::as_str))
        .chain(d.notes.iter().map(String::as_str));
    for line in lines {
        message.push_str("\n= ");
        message.push_str(line);
    }
    message
}

/// A secondary label with the place of its span in the Rust file:
/// `` `v` at src/main.rs:4:11: first defined here ``.
fn secondary(text: &str, at: Span, s: &estimator_spec::model::Span, label: &str) -> String {
    let start = at.start();
    let place = format!("{}:{}:{}", at.file(), start.line, start.column + 1);
    match text.get(s.start..s.end).filter(|t| short(t)) {
        Some(snippet) => format!("`{snippet}` at {place}: {label}"),
        None => format!("at {place}: {label}"),
    }
}

fn short(snippet: &str) -> bool {
    !snippet.is_empty() && snippet.chars().count() <= 24 && !snippet.contains('\n')
}

/// One `compile_error!` per diagnostic of the spec file, all at `at` (the path literal):
/// `path:line:column: message`, then the diagnostic as `estc check` renders it (source
/// line, marker, label, notes).
pub fn file_errors(diagnostics: &Diagnostics, at: Span) -> TokenStream {
    let name = diagnostics.file_name();
    let mut out = TokenStream::new();
    let rendered = diagnostics.rendered(false);
    for ((message, line, column), text) in diagnostics.iter().zip(&rendered) {
        let mut full = if line == 0 {
            message.to_owned()
        } else {
            format!("{name}:{line}:{column}: {message}")
        };
        // The rendering starts with `error: <message>`, which the line above replaces.
        let body = text
            .split_once('\n')
            .map_or("", |(_, rest)| rest)
            .trim_end();
        if !body.is_empty() {
            full.push('\n');
            full.push_str(body);
        }
        out.extend(error(at, at, &full));
    }
    out
}
