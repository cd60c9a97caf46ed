//! The specs shipped with the compiler (`specs/*.est`), compiled into this crate: the
//! built-in filters that the `generated` crate compiles and `estc run` recognises. Held
//! here, not read from a directory, so every crate that needs them finds them wherever it
//! is built from (a published package has no `../estimator-spec`).

/// One shipped spec: its file name under `specs/`, its estimator name (the file's stem)
/// and its source text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShippedSpec {
    pub file: &'static str,
    pub name: &'static str,
    pub source: &'static str,
}

macro_rules! shipped {
    ($($name:literal),* $(,)?) => {
        &[$(ShippedSpec {
            file: concat!($name, ".est"),
            name: $name,
            source: include_str!(concat!("../specs/", $name, ".est")),
        }),*]
    };
}

/// Every shipped spec, by file name.
pub const SHIPPED: &[ShippedSpec] = shipped![
    "ahrs",
    "calibration",
    "full",
    "gyro_calibration",
    "localisation",
    "localisation_guarded",
    "orientation",
    "orientation_es",
    "tracking",
    "tracking_es",
    "tracking_split",
];

impl ShippedSpec {
    /// The path the repository keeps it at, as generated headers and diagnostics name it.
    pub fn source_name(&self) -> String {
        format!("estimator-spec/specs/{}", self.file)
    }

    /// Parses and checks it (named by [`Self::source_name`] in diagnostics).
    pub fn load(&self) -> Result<crate::model::Estimator, crate::Diagnostics> {
        crate::parse_str(&self.source_name(), self.source)
    }
}

/// The shipped spec whose estimator is called `name`.
pub fn find(name: &str) -> Option<&'static ShippedSpec> {
    SHIPPED.iter().find(|s| s.name == name)
}

#[cfg(test)]
mod tests {
    use super::SHIPPED;

    /// The list is the directory: a spec added to `specs/` and not here fails.
    #[test]
    fn the_list_is_every_file_of_the_specs_directory() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("specs");
        let mut files: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|f| f.ends_with(".est"))
            .collect();
        files.sort();
        let listed: Vec<&str> = SHIPPED.iter().map(|s| s.file).collect();
        assert_eq!(files, listed);
    }

    /// Each checks, and declares the estimator its file is named after.
    #[test]
    fn each_spec_checks_and_is_named_after_its_file() {
        for spec in SHIPPED {
            let model = spec
                .load()
                .unwrap_or_else(|d| panic!("{}", d.render(false)));
            assert_eq!(model.name, spec.name, "{}", spec.file);
        }
    }
}
