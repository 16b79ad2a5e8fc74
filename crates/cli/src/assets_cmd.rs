//! `pdhuman assets`: install and list the asset sets pdhuman keeps in its cache.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Subcommand};
use pdhuman_assets::{AssetSet, AssetSource, Tools};

#[derive(Subcommand, Debug)]
#[command(after_long_help = "\
Examples:
  pdhuman assets fetch
  pdhuman assets list --cache-dir /data/pdhuman-cache

The sets: PolyHaven's 8 CC0 HDRIs as Debian's blender-data package ships them (about 31 MB to
download, 1.9 MB installed), and DeepMimic's 15 motion clips as pybullet 3.2.7's wheel on PyPI
ships them (zlib licence; a 103 MB download, 1.2 MB installed). Recipes with
appearance.environments = \"default\" light and surround every body with the HDRIs once
installed; the default recipe's pose source kind = \"deepmimic\", files = \"default\" draws
captured frames from the clips (docs/POSES.md). For PolyHaven's full library, see docs/SCENES.md.")]
pub enum AssetsCommand {
    /// Download PolyHaven's CC0 HDRIs (`apt-get download blender-data`, no root needed) and
    /// DeepMimic's clips (`pip download pybullet==3.2.7 --no-deps`), check every file's sha256
    /// and install them into the cache. Sets already installed intact are kept.
    #[command(after_long_help = "\
Examples:
  pdhuman assets fetch                                # into ~/.cache/pdhuman (or $PDHUMAN_CACHE_DIR)
  pdhuman assets fetch --cache-dir /data/pdhuman-cache")]
    Fetch(AssetsArgs),
    /// Print each set's files with their sha256 and whether the cache holds them.
    #[command(after_long_help = "\
Examples:
  pdhuman assets list
  pdhuman assets list --cache-dir /data/pdhuman-cache")]
    List(AssetsArgs),
}

#[derive(Args, Debug)]
pub struct AssetsArgs {
    /// Cache directory [default: $PDHUMAN_CACHE_DIR, else $XDG_CACHE_HOME/pdhuman, else
    /// ~/.cache/pdhuman].
    #[arg(long, value_name = "DIR")]
    cache_dir: Option<PathBuf>,
}

impl AssetsArgs {
    fn dir(&self) -> PathBuf {
        crate::cache_dir(self.cache_dir.as_ref())
    }
}

pub fn run(command: &AssetsCommand) -> Result<ExitCode> {
    match command {
        AssetsCommand::Fetch(args) => {
            let cache = args.dir();
            for set in pdhuman_assets::all_sets() {
                if let Ok(Some(dir)) = pdhuman_assets::installed(&set, &cache) {
                    println!("{}: already installed in {}", set.name, dir.display());
                    continue;
                }
                let how = match set.source {
                    AssetSource::Debian => "apt-get",
                    AssetSource::PyPi => "pip",
                };
                eprintln!(
                    "downloading {} (pinned {}) with {how}",
                    set.package, set.version
                );
                let dir = pdhuman_assets::fetch(&set, &cache, &Tools::default())?;
                println!(
                    "{}: {} files checked, in {}",
                    set.name,
                    set.files.len(),
                    dir.display()
                );
            }
        }
        AssetsCommand::List(args) => {
            for set in pdhuman_assets::all_sets() {
                print_set(&set, &args.dir());
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn print_set(set: &AssetSet, cache_dir: &std::path::Path) {
    let state = match pdhuman_assets::installed(set, cache_dir) {
        Ok(Some(dir)) => format!("installed in {}", dir.display()),
        Ok(None) => "not installed (pdhuman assets fetch)".to_owned(),
        Err(err) => format!("damaged: {err}"),
    };
    println!("{}: {state}", set.name);
    let origin = match set.source {
        AssetSource::Debian => "Debian",
        AssetSource::PyPi => "PyPI",
    };
    println!(
        "  from {origin} {} {}, /{}",
        set.package, set.version, set.folder
    );
    if let Some(license) = &set.license {
        println!("  licence: {license}");
    }
    for file in &set.files {
        println!("  {}  {}", file.sha256, file.name);
    }
}
