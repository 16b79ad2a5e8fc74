//! `pdhuman stats --plots DIR`: the dataset's distributions as PNG plots, beside the paper's means
//! (contract section 5): tau with the protocol thresholds, FoV against T_z, and the focal
//! length, FoV, T_z, camera distance, azimuth and elevation histograms. Where the recipe draws a
//! camera key from a density, its plot shows that density (scaled to the largest split) over the
//! histogram: the gap between the two is what the filters (radius or fill, visibility, tau) did.
//!
//! Plots are drawn with `plotters` into memory and encoded here; its text uses the same embedded
//! font as the contact sheet, so no system font is needed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use pdhuman_camera::Density;
use pdhuman_format::humandata::record_tau;
use pdhuman_format::record::SampleRecord;
use pdhuman_format::stats::PAPER_TABLE;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::ExportError;
use crate::draw::{Canvas, FONT_BYTES, FONT_NAME};
use crate::source::Dataset;

/// Every plot's size in pixels.
pub const PLOT_SIZE: (u32, u32) = (900, 560);
/// Histogram bins per plot.
pub const BINS: usize = 40;

const FONT: &str = "sans-serif";
const SPLIT_COLOURS: [RGBColor; 2] = [RGBColor(31, 119, 180), RGBColor(255, 127, 14)];
const OURS: RGBColor = RGBColor(20, 20, 20);
const PAPER: RGBColor = RGBColor(214, 39, 40);
const DENSITY: RGBColor = RGBColor(44, 160, 44);
/// Points on the drawn density's curve.
const DENSITY_POINTS: usize = 240;

/// One split's values, the plots' input.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitSeries {
    pub split: String,
    pub tau: Vec<f64>,
    /// Focal length scaled to a 512 px wide image, as the paper reports it.
    pub focal_512: Vec<f64>,
    pub fov_deg: Vec<f64>,
    pub t_z: Vec<f64>,
    /// Camera to body-centre distance, metres.
    pub distance_m: Vec<f64>,
    pub azimuth_deg: Vec<f64>,
    pub elevation_deg: Vec<f64>,
    /// The split's protocol thresholds from the recipe (empty for none).
    pub protocols: Vec<f64>,
}

impl SplitSeries {
    pub fn from_records(split: &str, records: &[SampleRecord], protocols: Vec<f64>) -> Self {
        let values = |f: fn(&SampleRecord) -> f64| records.iter().map(f).collect::<Vec<f64>>();
        Self {
            split: split.to_string(),
            tau: values(record_tau),
            focal_512: values(|r| r.camera.focal_px * 512.0 / f64::from(r.image_size[0].max(1))),
            fov_deg: values(|r| r.camera.fov_deg),
            t_z: values(|r| r.t_z),
            distance_m: values(|r| r.camera.distance_m),
            azimuth_deg: values(|r| r.camera.azimuth_deg),
            elevation_deg: values(|r| r.camera.elevation_deg),
            protocols,
        }
    }
}

/// Counts of `values` in `bins` equal bins over [lo, hi]; the last bin includes `hi`, values
/// outside are not counted.
pub fn histogram(values: &[f64], lo: f64, hi: f64, bins: usize) -> Vec<usize> {
    let mut counts = vec![0; bins];
    let width = (hi - lo) / bins as f64;
    for &v in values {
        if (lo..=hi).contains(&v) && width > 0.0 {
            counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
        }
    }
    counts
}

/// A range covering every value, widened where all values are equal so a bin has width.
fn value_range<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    match (lo.is_finite(), hi > lo) {
        (false, _) => (0.0, 1.0),
        (true, false) => (lo - 0.5, lo + 0.5),
        (true, true) => (lo, hi),
    }
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Reads the dataset and writes every plot into `out_dir`; returns the files written.
pub fn write_plots(dataset: &Dataset, out_dir: &Path) -> Result<Vec<PathBuf>, ExportError> {
    let mut series = Vec::new();
    for split in dataset.splits() {
        let records = dataset.records(split)?;
        let protocols = dataset.manifest.recipe["splits"][split.name()]["protocols"]
            .as_array()
            .map(|v| v.iter().filter_map(serde_json::Value::as_f64).collect())
            .unwrap_or_default();
        series.push(SplitSeries::from_records(split.name(), &records, protocols));
    }
    let mut written = Vec::new();
    let densities = drawn_densities(&dataset.manifest.recipe["camera"]);
    for (name, png) in render_plots(&series, &densities)? {
        let path = out_dir.join(name);
        pdhuman_format::files::write_atomic(&path, &png)?;
        written.push(path);
    }
    Ok(written)
}

/// The recipe's densities for the camera keys it draws, by key: the FoV, azimuth and elevation
/// always, `distance_m` when `framing = "distance"` (otherwise it is a filter). A key that does
/// not read as a density (a recipe from before densities existed reads fine) is left out.
pub fn drawn_densities(camera: &serde_json::Value) -> BTreeMap<&'static str, Density> {
    let distance_drawn = camera["framing"].as_str() == Some("distance");
    ["fov_deg", "azimuth_deg", "elevation_deg", "distance_m"]
        .into_iter()
        .filter(|&key| key != "distance_m" || distance_drawn)
        .filter_map(|key| {
            let density = serde_json::from_value(camera[key].clone()).ok()?;
            Some((key, density))
        })
        .collect()
}

/// The plots as (file name, PNG bytes); `densities` (by recipe key, see [`drawn_densities`])
/// are drawn over their histograms.
pub fn render_plots(
    series: &[SplitSeries],
    densities: &BTreeMap<&'static str, Density>,
) -> Result<Vec<(&'static str, Vec<u8>)>, ExportError> {
    plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES)
        .map_err(|_| ExportError::Font { name: FONT_NAME })?;
    let paper = PAPER_TABLE.iter().find(|row| row.0 == "train");
    let (paper_f, paper_fov, paper_t_z) =
        (paper.map(|p| p.3), paper.map(|p| p.4), paper.map(|p| p.5));
    type Pick = fn(&SplitSeries) -> &Vec<f64>;
    let histograms: [(&'static str, &str, &str, Pick, Option<f64>); 7] = [
        (
            "tau.png",
            "tau (max distortion T_z / z) with the protocol thresholds",
            "tau",
            |s| &s.tau,
            None,
        ),
        (
            "focal.png",
            "focal length at 512 px",
            "f (px, 512 px image)",
            |s| &s.focal_512,
            paper_f,
        ),
        (
            "fov.png",
            "field of view",
            "FoV (deg)",
            |s| &s.fov_deg,
            paper_fov,
        ),
        (
            "t_z.png",
            "pelvis depth T_z",
            "T_z (m)",
            |s| &s.t_z,
            paper_t_z,
        ),
        (
            "distance.png",
            "camera distance to the body centre",
            "distance (m)",
            |s| &s.distance_m,
            None,
        ),
        (
            "azimuth.png",
            "camera azimuth",
            "azimuth (deg)",
            |s| &s.azimuth_deg,
            None,
        ),
        (
            "elevation.png",
            "camera elevation",
            "elevation (deg)",
            |s| &s.elevation_deg,
            None,
        ),
    ];
    let mut out = Vec::new();
    for (name, title, axis, pick, paper_mean) in histograms {
        let thresholds = if name == "tau.png" {
            series
                .iter()
                .flat_map(|s| s.protocols.iter().map(|&t| (s.split.as_str(), t)))
                .collect()
        } else {
            Vec::new()
        };
        let density = match name {
            "fov.png" => densities.get("fov_deg"),
            "distance.png" => densities.get("distance_m"),
            "azimuth.png" => densities.get("azimuth_deg"),
            "elevation.png" => densities.get("elevation_deg"),
            _ => None,
        };
        let marks = Marks {
            paper_mean,
            thresholds: &thresholds,
            density,
        };
        let png = draw_png(name, |area| {
            histogram_plot(area, title, axis, series, pick, &marks)
        })?;
        out.push((name, png));
    }
    let png = draw_png("fov_tz.png", |area| {
        fov_tz_plot(area, series, paper_fov.zip(paper_t_z))
    })?;
    out.push(("fov_tz.png", png));
    Ok(out)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type DrawResult = Result<(), String>;

fn draw_png(
    name: &str,
    draw: impl FnOnce(&Area<'_>) -> DrawResult,
) -> Result<Vec<u8>, ExportError> {
    let (width, height) = PLOT_SIZE;
    let mut pixels = vec![255u8; width as usize * height as usize * 3];
    {
        let area = BitMapBackend::with_buffer(&mut pixels, PLOT_SIZE).into_drawing_area();
        draw(&area)
            .and_then(|()| area.present().map_err(|e| e.to_string()))
            .map_err(|message| ExportError::Plot {
                plot: name.to_string(),
                message,
            })?;
    }
    Canvas {
        width,
        height,
        pixels,
    }
    .encode_png()
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// What a histogram shows besides the splits' bars and means.
struct Marks<'a> {
    /// The paper's train mean (red).
    paper_mean: Option<f64>,
    /// Vertical lines at (split, tau).
    thresholds: &'a [(&'a str, f64)],
    /// The recipe's density for the plotted key (green), scaled to the largest split.
    density: Option<&'a Density>,
}

/// Per split a translucent histogram and its mean (in the split's colour), then the `marks`.
fn histogram_plot(
    area: &Area<'_>,
    title: &str,
    axis: &str,
    series: &[SplitSeries],
    pick: fn(&SplitSeries) -> &Vec<f64>,
    marks: &Marks<'_>,
) -> DrawResult {
    let Marks {
        paper_mean,
        thresholds,
        density,
    } = *marks;
    area.fill(&WHITE).map_err(err)?;
    let (mut lo, mut hi) = value_range(
        series
            .iter()
            .flat_map(|s| pick(s).iter())
            .chain(paper_mean.iter())
            .chain(thresholds.iter().map(|(_, t)| t)),
    );
    let pad = (hi - lo) * 0.03;
    (lo, hi) = (lo - pad, hi + pad);
    let counts: Vec<Vec<usize>> = series
        .iter()
        .map(|s| histogram(pick(s), lo, hi, BINS))
        .collect();
    let bin = (hi - lo) / BINS as f64;
    // Expected samples per bin of the largest split, had it followed the density exactly.
    let largest = series.iter().map(|s| pick(s).len()).max().unwrap_or(0) as f64;
    let curve: Vec<(f64, f64)> = density
        .map(|d| {
            (0..=DENSITY_POINTS)
                .map(|i| lo + (hi - lo) * i as f64 / DENSITY_POINTS as f64)
                .map(|x| (x, d.pdf(x) * largest * bin))
                .collect()
        })
        .unwrap_or_default();
    let highest_count = counts.iter().flatten().copied().max().unwrap_or(0).max(1) as f64;
    let top = curve.iter().map(|p| p.1).fold(highest_count, f64::max) * 1.15;
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 22))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(56)
        .build_cartesian_2d(lo..hi, 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(axis)
        .y_desc("samples")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(err)?;
    for (k, (s, c)) in series.iter().zip(&counts).enumerate() {
        let colour = SPLIT_COLOURS[k % SPLIT_COLOURS.len()];
        let bars = c.iter().enumerate().map(|(i, &n)| {
            Rectangle::new(
                [
                    (lo + i as f64 * bin, 0.0),
                    (lo + (i + 1) as f64 * bin, n as f64),
                ],
                colour.mix(0.45).filled(),
            )
        });
        chart
            .draw_series(bars)
            .map_err(err)?
            .label(format!("{} ({} samples)", s.split, pick(s).len()))
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.mix(0.45).filled())
            });
        if let Some(m) = mean(pick(s)) {
            chart
                .draw_series(LineSeries::new(
                    [(m, 0.0), (m, top)],
                    colour.stroke_width(2),
                ))
                .map_err(err)?
                .label(format!("{} mean {m:.2}", s.split))
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 14, y)], colour.stroke_width(2))
                });
        }
    }
    if !curve.is_empty() {
        chart
            .draw_series(LineSeries::new(curve, DENSITY.stroke_width(2)))
            .map_err(err)?
            .label("recipe density before the filters")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 14, y)], DENSITY.stroke_width(2)));
    }
    if let Some(m) = paper_mean {
        chart
            .draw_series(LineSeries::new([(m, 0.0), (m, top)], PAPER.stroke_width(3)))
            .map_err(err)?
            .label(format!("paper train mean {m}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 14, y)], PAPER.stroke_width(3)));
    }
    for (k, &(split, t)) in thresholds.iter().enumerate() {
        let protocol = 1 + thresholds[..k].iter().filter(|(s, _)| *s == split).count();
        chart
            .draw_series(LineSeries::new([(t, 0.0), (t, top)], OURS.stroke_width(1)))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                // Half-way up, clear of the legend in the upper right.
                format!(" {split} p{protocol}"),
                (t, top * 0.55),
                (FONT, 13),
            )))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// FoV against T_z, one colour per split, with the paper's train means as a red cross.
fn fov_tz_plot(area: &Area<'_>, series: &[SplitSeries], paper: Option<(f64, f64)>) -> DrawResult {
    area.fill(&WHITE).map_err(err)?;
    let (fov_lo, fov_hi) = value_range(
        series
            .iter()
            .flat_map(|s| s.fov_deg.iter())
            .chain(paper.iter().map(|p| &p.0)),
    );
    let (tz_lo, tz_hi) = value_range(
        series
            .iter()
            .flat_map(|s| s.t_z.iter())
            .chain(paper.iter().map(|p| &p.1)),
    );
    let (fov_pad, tz_pad) = ((fov_hi - fov_lo) * 0.05, (tz_hi - tz_lo) * 0.05);
    let mut chart = ChartBuilder::on(area)
        .caption("FoV against pelvis depth T_z (the dolly zoom)", (FONT, 22))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(56)
        .build_cartesian_2d(
            fov_lo - fov_pad..fov_hi + fov_pad,
            tz_lo - tz_pad..tz_hi + tz_pad,
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("FoV (deg)")
        .y_desc("T_z (m)")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(err)?;
    for (k, s) in series.iter().enumerate() {
        let colour = SPLIT_COLOURS[k % SPLIT_COLOURS.len()];
        let points = s
            .fov_deg
            .iter()
            .zip(&s.t_z)
            .map(|(&f, &z)| Circle::new((f, z), 3, colour.mix(0.6).filled()));
        chart
            .draw_series(points)
            .map_err(err)?
            .label(format!("{} ({} samples)", s.split, s.fov_deg.len()))
            .legend(move |(x, y)| Circle::new((x + 7, y), 4, colour.filled()));
    }
    if let Some((fov, t_z)) = paper {
        chart
            .draw_series(std::iter::once(Cross::new(
                (fov, t_z),
                9,
                PAPER.stroke_width(3),
            )))
            .map_err(err)?
            .label(format!("paper train mean ({fov} deg, {t_z} m)"))
            .legend(|(x, y)| Cross::new((x + 7, y), 5, PAPER.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_counts_match_a_hand_count() {
        // Bins of width 0.5 over [1, 3]: [1, 1.5) [1.5, 2) [2, 2.5) [2.5, 3].
        let values = [1.0, 1.2, 1.5, 2.49, 3.0, 3.01, 0.99];
        assert_eq!(histogram(&values, 1.0, 3.0, 4), vec![2, 1, 1, 1]);
    }

    #[test]
    fn ranges_cover_the_values_and_never_collapse() {
        assert_eq!(value_range([2.0, -1.0, 4.0].iter()), (-1.0, 4.0));
        assert_eq!(value_range([2.0].iter()), (1.5, 2.5));
        assert_eq!(value_range(std::iter::empty()), (0.0, 1.0));
    }

    #[test]
    fn plots_are_pngs_of_the_plot_size_with_ink() {
        let s = SplitSeries {
            split: "test".into(),
            tau: vec![1.5, 2.0, 3.1],
            focal_512: vec![200.0, 250.0, 300.0],
            fov_deg: vec![80.0, 100.0, 120.0],
            t_z: vec![0.8, 1.2, 2.0],
            distance_m: vec![0.9, 1.3, 2.1],
            azimuth_deg: vec![-90.0, 0.0, 90.0],
            elevation_deg: vec![-10.0, 5.0, 30.0],
            protocols: vec![1.4, 1.8],
        };
        let camera = serde_json::json!({
            "fov_deg": {"density": "power", "range": [10.0, 140.0], "exponent": 2.0},
            "distance_m": [0.5, 10.0],
            "azimuth_deg": [-180.0, 180.0],
        });
        let densities = drawn_densities(&camera);
        // distance_m filters (no framing = "distance"), so only the drawn keys have a density.
        assert_eq!(
            densities.keys().copied().collect::<Vec<_>>(),
            ["azimuth_deg", "fov_deg"]
        );
        let plots = render_plots(&[s], &densities).unwrap();
        let names: Vec<&str> = plots.iter().map(|p| p.0).collect();
        assert_eq!(
            names,
            [
                "tau.png",
                "focal.png",
                "fov.png",
                "t_z.png",
                "distance.png",
                "azimuth.png",
                "elevation.png",
                "fov_tz.png"
            ]
        );
        for (name, png) in plots {
            let image = image::load_from_memory(&png).unwrap().into_rgb8();
            assert_eq!(image.dimensions(), PLOT_SIZE, "{name}");
            let red = image
                .pixels()
                .filter(|p| p.0 == [PAPER.0, PAPER.1, PAPER.2])
                .count();
            let blue = image
                .pixels()
                .filter(|p| p.0 == [SPLIT_COLOURS[0].0, SPLIT_COLOURS[0].1, SPLIT_COLOURS[0].2])
                .count();
            assert!(
                blue > 0,
                "{name}: the split's mean line or points are drawn"
            );
            let green = image
                .pixels()
                .filter(|p| p.0 == [DENSITY.0, DENSITY.1, DENSITY.2])
                .count();
            let has_density = ["fov.png", "azimuth.png"].contains(&name);
            assert_eq!(
                green > 0,
                has_density,
                "{name}: the recipe's density is drawn exactly where the recipe draws the key"
            );
            let has_paper = ["focal.png", "fov.png", "t_z.png", "fov_tz.png"].contains(&name);
            assert_eq!(
                red > 0,
                has_paper,
                "{name}: the paper's mean is drawn exactly where the paper has one"
            );
        }
    }
}
