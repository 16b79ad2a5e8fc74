//! `pdhuman preview`: a contact sheet of a dataset's first samples.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;
use pdhuman_export::preview::{PreviewOptions, contact_sheet};
use pdhuman_export::source::Dataset;
use pdhuman_format::Split;

use crate::split_arg::split_parser;

#[derive(Args, Debug)]
#[command(after_long_help = "\
One row per sample: the RGB image with the 2D joints (green visible, red hidden), the SMPL
skeleton and the tight box; the part index I; U (red) and V (green); the distortion image
T_z / z with its colour bar; the depth (near bright); the person mask (white on the body, blue
where only what the person wears is). Under each row: id, FoV, T_z, tau and the depth range.
Tiles are scaled nearest-neighbour, so every label pixel is a value of its file.

Example:
  pdhuman preview out/ci-tiny --out preview.png --split test --count 4")]
pub struct PreviewArgs {
    /// The dataset directory.
    dir: PathBuf,
    /// The PNG to write.
    #[arg(long, value_name = "FILE.png")]
    out: PathBuf,
    /// How many samples (the first N of the split).
    #[arg(long, value_name = "N", default_value_t = 8)]
    count: usize,
    /// Which split.
    #[arg(long, value_name = "S", value_parser = split_parser(), default_value = "train")]
    split: Split,
    /// Tile width in pixels [default: the image width, at most 256].
    #[arg(long, value_name = "PX")]
    tile: Option<u32>,
}

pub fn run(args: &PreviewArgs) -> Result<ExitCode> {
    let dataset = Dataset::open(&args.dir)?;
    let options = PreviewOptions {
        split: args.split,
        count: args.count,
        tile_width: args.tile,
    };
    let sheet = contact_sheet(&dataset, &options)?;
    pdhuman_format::files::write_atomic(&args.out, &sheet.encode_png()?)?;
    eprintln!(
        "{}: {}x{} contact sheet of {} {} samples",
        args.out.display(),
        sheet.width,
        sheet.height,
        args.count.min(dataset.records(args.split)?.len()),
        args.split
    );
    Ok(ExitCode::SUCCESS)
}
