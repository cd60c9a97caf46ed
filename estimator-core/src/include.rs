//! [`include_filter!`](crate::include_filter): a module generated into `OUT_DIR` by a
//! build script (`estc_build::compile`) included in the crate that uses it.

/// Includes the filter module a build script generated into `OUT_DIR` (with
/// `estc_build::compile` or `estc_build::Config`; the file is `OUT_DIR/<estimator>.rs`,
/// named after the spec's `estimator` declaration).
///
/// A generated file is a list of items (constants, `State`, `Params`, `Filter`, …) meant to
/// be the body of a module, so the usual form declares that module:
///
/// ```text
/// // OUT_DIR/tracking.rs, from `estimator tracking;`
/// estimator_core::include_filter!(pub mod tracking);
///
/// let mut filter = tracking::Filter::new();
/// filter.predict(0.04, &tracking::Inputs::default());
/// ```
///
/// expands to
///
/// ```text
/// #[allow(dead_code, non_snake_case, clippy::all, clippy::pedantic)]
/// pub mod tracking {
///     include!(concat!(env!("OUT_DIR"), "/tracking.rs"));
/// }
/// ```
///
/// (the allowances cover the spec's own names, such as a parameter `S_g`, and the parts of
/// the API a program does not use). Attributes before `mod` (docs, `cfg`) and any
/// visibility are kept. `include_filter!("tracking")` includes the items alone, for a
/// module you declare yourself.
///
/// (The examples are not compiled here: `OUT_DIR` exists only in a crate with a build
/// script; `estc-build`'s tests build such a crate.)
#[macro_export]
macro_rules! include_filter {
    ($(#[$attr:meta])* $vis:vis mod $name:ident) => {
        $(#[$attr])*
        #[allow(dead_code, non_snake_case, clippy::all, clippy::pedantic)]
        $vis mod $name {
            $crate::include_filter!(@file stringify!($name));
        }
    };
    ($name:literal) => {
        $crate::include_filter!(@file $name);
    };
    (@file $name:expr) => {
        include!(concat!(env!("OUT_DIR"), "/", $name, ".rs"));
    };
}
