//! `--split S` as the [`Split`] type, for every command that reads one split: `--help` lists the
//! choices and a wrong name is refused with them (and a suggestion when one is close).

use clap::builder::{PossibleValuesParser, TypedValueParser};
use pdhuman_format::Split;

/// The value parser of a `--split` option: `train` or `test`.
pub fn split_parser() -> impl TypedValueParser<Value = Split> {
    PossibleValuesParser::new(Split::ALL.map(Split::name)).try_map(|name| name.parse::<Split>())
}

/// A sample named by its id (`00000002`) or as check and preview print it (`test/00000002`),
/// with `--split` when given: the split it names and its id. `--split` and a `split/` prefix
/// that disagree are an error; neither means the training split.
pub fn sample_in_split(sample: &str, split: Option<Split>) -> anyhow::Result<(Split, String)> {
    let Some((prefix, id)) = sample.split_once('/') else {
        return Ok((split.unwrap_or(Split::Train), sample.to_string()));
    };
    let named: Split = prefix.parse().map_err(|e| {
        anyhow::anyhow!("sample {sample:?}: {e} before the '/' (e.g. test/00000002)")
    })?;
    if let Some(split) = split
        && split != named
    {
        anyhow::bail!(
            "sample {sample:?} is in the {named} split, but --split says {split}; give the split once"
        );
    }
    Ok((named, id.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_takes_its_split_from_the_prefix_or_the_option() {
        let id = |s: &str| s.to_string();
        assert_eq!(
            sample_in_split("00000002", None).unwrap(),
            (Split::Train, id("00000002"))
        );
        assert_eq!(
            sample_in_split("00000002", Some(Split::Test)).unwrap(),
            (Split::Test, id("00000002"))
        );
        assert_eq!(
            sample_in_split("test/00000002", None).unwrap(),
            (Split::Test, id("00000002"))
        );
        assert_eq!(
            sample_in_split("test/00000002", Some(Split::Test)).unwrap(),
            (Split::Test, id("00000002"))
        );
        let clash = sample_in_split("test/00000002", Some(Split::Train)).unwrap_err();
        assert!(clash.to_string().contains("--split says train"), "{clash}");
        let unknown = sample_in_split("val/00000002", None).unwrap_err();
        assert!(unknown.to_string().contains("\"val\""), "{unknown}");
    }
}
