//! What a split's people wear (`pdhuman stats`): the share of samples in each garment type, hair
//! style and footwear, from the records, and the clothed margin, from the images: how much of the
//! person mask lies beyond the bare body's IUV pixels (docs/CLOTHING.md, "How dressed they are").

use std::collections::BTreeMap;
use std::fmt::Write as _;

use pdhuman_format::record::SampleRecord;
use rayon::prelude::*;

use crate::ExportError;
use crate::source::Dataset;

/// A garment whose recorded ease exceeds this stands off the body (metres).
pub const STANDING_OFF_M: f64 = 0.01;
/// How many samples the clothed margin reads the images of (the first of the split).
pub const MARGIN_SAMPLES: usize = 2000;
/// The margin the wide-cut share counts.
pub const WIDE_MARGIN: f64 = 0.2;

/// The wear figures of one split.
#[derive(Debug, Clone, PartialEq)]
pub struct WearStats {
    pub samples: usize,
    /// Samples whose records say what they wear with geometry (`appearance.garments` present).
    pub dressed: usize,
    /// Dressed samples wearing each garment type.
    pub garments: BTreeMap<String, usize>,
    pub hair_styles: BTreeMap<String, usize>,
    pub shoes: BTreeMap<String, usize>,
    /// Dressed samples with a garment whose ease exceeds [`STANDING_OFF_M`].
    pub standing_off: usize,
    /// `None` for a records-only dataset.
    pub margin: Option<ClothedMargin>,
}

/// `(mask pixels - IUV body pixels) / mask pixels` over the first [`MARGIN_SAMPLES`] samples.
#[derive(Debug, Clone, PartialEq)]
pub struct ClothedMargin {
    pub samples: usize,
    pub median: f64,
    pub p90: f64,
    /// Share of those samples with a margin of at least [`WIDE_MARGIN`].
    pub wide_share: f64,
    /// IUV body pixels outside the mask, summed over the samples (0 in a sound dataset).
    pub body_outside_mask: usize,
}

/// The wear figures of `records` (one split of `dataset`, in index order); the margin reads
/// images only when the dataset has them.
pub fn wear_stats(dataset: &Dataset, records: &[SampleRecord]) -> Result<WearStats, ExportError> {
    let mut stats = WearStats {
        samples: records.len(),
        dressed: 0,
        garments: BTreeMap::new(),
        hair_styles: BTreeMap::new(),
        shoes: BTreeMap::new(),
        standing_off: 0,
        margin: None,
    };
    for record in records {
        let look = &record.appearance;
        let Some(garments) = &look.garments else {
            continue;
        };
        stats.dressed += 1;
        for garment in garments {
            *stats.garments.entry(garment.kind.clone()).or_default() += 1;
        }
        if garments.iter().any(|g| g.ease_m > STANDING_OFF_M) {
            stats.standing_off += 1;
        }
        for (counts, value) in [
            (&mut stats.hair_styles, &look.hair_style),
            (&mut stats.shoes, &look.shoes),
        ] {
            if let Some(value) = value {
                *counts.entry(value.clone()).or_default() += 1;
            }
        }
    }
    let first = &records[..records.len().min(MARGIN_SAMPLES)];
    if first.iter().all(|r| r.files.is_some()) && !first.is_empty() {
        stats.margin = Some(clothed_margin(dataset, first)?);
    }
    Ok(stats)
}

/// The margin of each record's images, then its quantiles.
fn clothed_margin(
    dataset: &Dataset,
    records: &[SampleRecord],
) -> Result<ClothedMargin, ExportError> {
    let per_sample = records
        .par_iter()
        .map(|record| {
            let person = dataset.load_person(record, "the clothed margin")?;
            let mask = person.mask.iter().filter(|&&m| m == 255).count();
            let body = person.part.iter().filter(|&&i| i > 0).count();
            let outside = person
                .part
                .iter()
                .zip(&person.mask)
                .filter(|&(&i, &m)| i > 0 && m != 255)
                .count();
            let margin = if mask > 0 {
                (mask.saturating_sub(body)) as f64 / mask as f64
            } else {
                0.0
            };
            Ok((margin, outside))
        })
        .collect::<Result<Vec<_>, ExportError>>()?;
    let mut margins: Vec<f64> = per_sample.iter().map(|(m, _)| *m).collect();
    margins.sort_by(f64::total_cmp);
    let quantile = |q: f64| margins[((margins.len() - 1) as f64 * q).round() as usize];
    Ok(ClothedMargin {
        samples: margins.len(),
        median: quantile(0.5),
        p90: quantile(0.9),
        wide_share: margins.iter().filter(|&&m| m >= WIDE_MARGIN).count() as f64
            / margins.len() as f64,
        body_outside_mask: per_sample.iter().map(|(_, o)| o).sum(),
    })
}

/// The figures as `pdhuman stats` prints them; empty when no record says what it wears.
pub fn render_wear_stats(split: &str, stats: &WearStats) -> String {
    let mut out = String::new();
    if stats.dressed == 0 {
        return out;
    }
    let pct = |n: usize| 100.0 * n as f64 / stats.dressed as f64;
    let _ = writeln!(
        out,
        "{split}: what {} of {} people wear (garments with geometry; shares of them)",
        stats.dressed, stats.samples
    );
    let _ = writeln!(
        out,
        "  {:<10}{:.1} % wear a garment standing off the body (ease > {} cm)",
        "ease",
        pct(stats.standing_off),
        STANDING_OFF_M * 100.0
    );
    for (name, counts) in [
        ("garments", &stats.garments),
        ("hair", &stats.hair_styles),
        ("shoes", &stats.shoes),
    ] {
        let items: Vec<String> = counts
            .iter()
            .map(|(kind, &n)| format!("{kind} {:.1} %", pct(n)))
            .collect();
        let _ = writeln!(out, "  {name:<10}{}", items.join(", "));
    }
    if let Some(m) = &stats.margin {
        let _ = writeln!(
            out,
            "  {:<10}(mask - IUV body) / mask over the first {} samples: median {:.3}, p90 {:.3}, \
             {:.1} % at {WIDE_MARGIN} or more; IUV body pixels outside the mask: {}",
            "margin",
            m.samples,
            m.median,
            m.p90,
            100.0 * m.wide_share,
            m.body_outside_mask
        );
    }
    out
}
