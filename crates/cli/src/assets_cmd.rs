//! `pdhuman assets`: install and list the asset sets pdhuman keeps in its cache.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Subcommand};
use pdhuman_assets::{AssetSet, Tools};

#[derive(Subcommand, Debug)]
#[command(after_long_help = "\
Examples:
  pdhuman assets fetch
  pdhuman assets list --cache-dir /data/pdhuman-cache

The set is PolyHaven's 8 CC0 HDRIs as Debian's blender-data package ships them (about 31 MB to
download, 1.9 MB installed). Recipes with appearance.environments = \"default\" light and surround
every body with them once installed. For PolyHaven's full library, see docs/SCENES.md.")]
pub enum AssetsCommand {
    /// Download PolyHaven's CC0 HDRIs (`apt-get download blender-data`, no root needed), check
    /// every file's sha256 and install them into the cache.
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
    let set = pdhuman_assets::polyhaven_blender_data();
    match command {
        AssetsCommand::Fetch(args) => {
            eprintln!(
                "downloading {} (pinned {}) with apt-get",
                set.package, set.version
            );
            let dir = pdhuman_assets::fetch(&set, &args.dir(), &Tools::default())?;
            println!(
                "{}: {} files checked, in {}",
                set.name,
                set.files.len(),
                dir.display()
            );
        }
        AssetsCommand::List(args) => print_set(&set, &args.dir()),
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
    println!(
        "  from Debian {} {}, /{}",
        set.package, set.version, set.folder
    );
    for file in &set.files {
        println!("  {}  {}", file.sha256, file.name);
    }
}
