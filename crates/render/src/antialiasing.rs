//! The antialiasing of the RGB image: one type for the renderer, the recipe and the CLI, spelled
//! the same everywhere ("fxaa", "msaa4", "none").

use std::fmt;
use std::str::FromStr;

/// How the RGB image is antialiased; label images never are (they are the surface seen through
/// the pixel's centre, see the crate docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Antialiasing {
    /// The single-sample image of [`Antialiasing::None`], then a post-process filter of the
    /// FXAA 3.11 class on the RGB image only: most of MSAA's smoothing of silhouettes (figures in
    /// docs/PERFORMANCE.md) at a small fraction of its cost, the labels untouched.
    #[default]
    Fxaa,
    /// 4x MSAA resolved: smooth silhouettes like a photograph's, so a network trained on the
    /// images does not learn from staircase edges. About twice the render time on lavapipe.
    Msaa4,
    /// One sample per pixel, at the pixel centre like the labels: the body is drawn once for the
    /// image and the labels together, for fast previews and benchmarks (docs/PERFORMANCE.md).
    None,
}

impl Antialiasing {
    /// Every variant, in the order error messages list them.
    pub const ALL: [Antialiasing; 3] =
        [Antialiasing::Fxaa, Antialiasing::Msaa4, Antialiasing::None];

    /// The lowercase name used in recipes, on the command line and in `dataset.json` (serde's
    /// spelling of the variant).
    pub fn name(self) -> &'static str {
        match self {
            Antialiasing::Fxaa => "fxaa",
            Antialiasing::Msaa4 => "msaa4",
            Antialiasing::None => "none",
        }
    }

    /// Samples per pixel of the RGB target.
    pub(crate) fn samples(self) -> u32 {
        match self {
            Antialiasing::Msaa4 => 4,
            Antialiasing::Fxaa | Antialiasing::None => 1,
        }
    }
}

impl fmt::Display for Antialiasing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A string that names no [`Antialiasing`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("antialiasing: expected {}, found {found:?}", accepted_names())]
pub struct ParseAntialiasingError {
    pub found: String,
}

/// `"fxaa", "msaa4" or "none"`.
fn accepted_names() -> String {
    let quoted = Antialiasing::ALL.map(|a| format!("{:?}", a.name()));
    let (last, rest) = quoted.split_last().expect("at least one variant");
    format!("{} or {last}", rest.join(", "))
}

impl FromStr for Antialiasing {
    type Err = ParseAntialiasingError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Antialiasing::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| ParseAntialiasingError {
                found: s.to_owned(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_display_from_str_and_serde() {
        for (variant, name) in [
            (Antialiasing::Fxaa, "fxaa"),
            (Antialiasing::Msaa4, "msaa4"),
            (Antialiasing::None, "none"),
        ] {
            assert_eq!(variant.to_string(), name);
            assert_eq!(name.parse::<Antialiasing>(), Ok(variant));
            let json = serde_json::to_string(&variant).unwrap();
            assert_eq!(json, format!("\"{name}\""));
            assert_eq!(
                serde_json::from_str::<Antialiasing>(&json).unwrap(),
                variant
            );
        }
    }

    #[test]
    fn fxaa_is_the_default() {
        assert_eq!(Antialiasing::default(), Antialiasing::Fxaa);
    }

    #[test]
    fn unknown_names_list_the_accepted_ones() {
        let err = "MSAA4".parse::<Antialiasing>().unwrap_err().to_string();
        assert_eq!(
            err,
            "antialiasing: expected \"fxaa\", \"msaa4\" or \"none\", found \"MSAA4\""
        );
    }
}
