//! Fetching a set from its Debian package: `apt-get download` (no root needed), only the set's
//! folder unpacked with `dpkg-deb --fsys-tarfile | tar -x`, the listed files checked by sha256
//! and moved into the cache in one rename, so a cache never holds half a set.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use crate::{AssetError, AssetSet};

/// The programs a fetch runs; by name on `PATH` by default.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tools {
    pub apt_get: PathBuf,
    pub dpkg_deb: PathBuf,
    pub tar: PathBuf,
}

impl Default for Tools {
    fn default() -> Self {
        Tools {
            apt_get: "apt-get".into(),
            dpkg_deb: "dpkg-deb".into(),
            tar: "tar".into(),
        }
    }
}

/// Downloads `set`'s package, installs its files into [`AssetSet::install_dir`] of `cache_dir`
/// (replacing what was there) and returns that folder.
pub fn fetch(set: &AssetSet, cache_dir: &Path, tools: &Tools) -> Result<PathBuf, AssetError> {
    let target = set.install_dir(cache_dir);
    let io = |path: &Path, action: &'static str| {
        let path = path.to_path_buf();
        move |source| AssetError::Io {
            set: set.name.clone(),
            path,
            action,
            source,
        }
    };
    let parent = target.parent().unwrap_or(cache_dir);
    std::fs::create_dir_all(parent).map_err(io(parent, "create the folder"))?;
    let work = tempfile::Builder::new()
        .prefix(".fetch-")
        .tempdir_in(parent)
        .map_err(io(parent, "create a temporary folder"))?;
    let run = Runner {
        set,
        tools,
        target: &target,
    };

    let download = work.path().join("download");
    std::fs::create_dir(&download).map_err(io(&download, "create the folder"))?;
    run.output(
        Command::new(&tools.apt_get)
            .args(["download", &set.package])
            .current_dir(&download)
            .stdin(Stdio::null()),
        &tools.apt_get,
    )?;
    let deb = find_deb(&download).map_err(io(&download, "find the downloaded .deb in it"))?;
    let version = run.output(
        Command::new(&tools.dpkg_deb)
            .arg("--field")
            .arg(&deb)
            .arg("Version"),
        &tools.dpkg_deb,
    )?;
    let version = String::from_utf8_lossy(&version.stdout).trim().to_owned();

    let root = work.path().join("root");
    std::fs::create_dir(&root).map_err(io(&root, "create the folder"))?;
    run.unpack(&deb, &root)?;
    let staged = work.path().join("set");
    std::fs::create_dir(&staged).map_err(io(&staged, "create the folder"))?;
    for file in &set.files {
        let from = root.join(&set.folder).join(&file.name);
        if from.is_file() {
            std::fs::rename(&from, staged.join(&file.name)).map_err(io(&from, "move it"))?;
        }
    }
    if let Err(err) = set.verify(&staged) {
        if version != set.version {
            return Err(AssetError::OtherVersion {
                set: set.name.clone(),
                package: set.package.clone(),
                expected: set.version.clone(),
                found: version,
                detail: err.to_string(),
            });
        }
        return Err(err);
    }
    if target.exists() {
        std::fs::remove_dir_all(&target).map_err(io(&target, "replace it"))?;
    }
    std::fs::rename(&staged, &target).map_err(io(&target, "move the checked files there"))?;
    Ok(target)
}

/// Runs the fetch's commands, turning failures into errors that say what to do.
struct Runner<'a> {
    set: &'a AssetSet,
    tools: &'a Tools,
    target: &'a Path,
}

impl Runner<'_> {
    fn missing_tool(&self, tool: &Path, source: std::io::Error) -> AssetError {
        AssetError::MissingTool {
            set: self.set.name.clone(),
            tool: tool.display().to_string(),
            package: self.set.package.clone(),
            version: self.set.version.clone(),
            folder: format!("/{}", self.set.folder),
            target: self.target.to_path_buf(),
            source,
        }
    }

    fn failed(&self, command: &Command, status: String, stderr: &[u8]) -> AssetError {
        let stderr = String::from_utf8_lossy(stderr);
        let words: Vec<String> = std::iter::once(command.get_program())
            .chain(command.get_args())
            .map(|w| w.to_string_lossy().into_owned())
            .collect();
        AssetError::Command {
            set: self.set.name.clone(),
            command: words.join(" "),
            status,
            stderr: stderr
                .trim()
                .lines()
                .last()
                .unwrap_or("no output")
                .to_owned(),
            package: self.set.package.clone(),
            version: self.set.version.clone(),
        }
    }

    /// Runs `command` to completion (its stdin as the caller set it); a non-zero exit is an error
    /// quoting its last stderr line.
    fn output(&self, command: &mut Command, tool: &Path) -> Result<Output, AssetError> {
        let output = command.output().map_err(|e| self.missing_tool(tool, e))?;
        if !output.status.success() {
            return Err(self.failed(command, output.status.to_string(), &output.stderr));
        }
        Ok(output)
    }

    /// `dpkg-deb --fsys-tarfile DEB | tar -x -C ROOT --wildcards ./FOLDER/*`.
    fn unpack(&self, deb: &Path, root: &Path) -> Result<(), AssetError> {
        let mut listing = Command::new(&self.tools.dpkg_deb);
        listing.arg("--fsys-tarfile").arg(deb);
        let mut dpkg = listing
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| self.missing_tool(&self.tools.dpkg_deb, e))?;
        let tarfile = dpkg
            .stdout
            .take()
            .map(Stdio::from)
            .unwrap_or_else(Stdio::null);
        let mut extract = Command::new(&self.tools.tar);
        extract
            .arg("-x")
            .arg("-C")
            .arg(root)
            .arg("--wildcards")
            .arg(format!("./{}/*", self.set.folder))
            .stdin(tarfile);
        // tar's failure first: when tar stops early, dpkg-deb only reports a broken pipe.
        let tar = self.output(&mut extract, &self.tools.tar);
        let dpkg = dpkg
            .wait_with_output()
            .map_err(|e| self.missing_tool(&self.tools.dpkg_deb, e))?;
        tar?;
        if !dpkg.status.success() {
            return Err(self.failed(&listing, dpkg.status.to_string(), &dpkg.stderr));
        }
        Ok(())
    }
}

/// The one `.deb` `apt-get download` left in `folder`.
fn find_deb(folder: &Path) -> std::io::Result<PathBuf> {
    for entry in std::fs::read_dir(folder)? {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "deb") {
            return Ok(path);
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::NotFound,
        "apt-get download succeeded but left no .deb file",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sha2::{Digest, Sha256};
    use std::os::unix::fs::PermissionsExt;

    fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, format!("#!/bin/sh\n{body}\n")).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
        path
    }

    fn set_of(files: &[(&str, &[u8])], version: &str) -> AssetSet {
        let mut list =
            format!("# package: pdhuman-test-data\n# version: {version}\n# folder: usr/share/t\n");
        for (name, bytes) in files {
            list += &format!("{}  {name}\n", hex::encode(Sha256::digest(bytes)));
        }
        AssetSet::parse("test-set", &list).unwrap()
    }

    /// An apt-get that cannot find the package (apt's exit code 100) gives an error that names
    /// the command, quotes apt and says what to do; the cache is left untouched.
    #[test]
    fn an_unavailable_package_is_a_clear_error() {
        let bin = tempfile::tempdir().unwrap();
        let apt = script(
            bin.path(),
            "apt-get",
            "echo 'E: Unable to locate package pdhuman-test-data' >&2; exit 100",
        );
        let cache = tempfile::tempdir().unwrap();
        let set = set_of(&[("a.exr", b"a")], "1");
        let tools = Tools {
            apt_get: apt,
            ..Tools::default()
        };
        let err = fetch(&set, cache.path(), &tools).unwrap_err();
        let message = err.to_string();
        assert!(matches!(err, AssetError::Command { .. }), "{message}");
        for part in [
            "download pdhuman-test-data",
            "exit status: 100",
            "Unable to locate package",
            "sudo apt-get update",
        ] {
            assert!(message.contains(part), "{part:?} not in {message}");
        }
        assert!(!set.install_dir(cache.path()).exists());
        let left: Vec<_> = std::fs::read_dir(cache.path().join("environments"))
            .unwrap()
            .collect();
        assert!(left.is_empty(), "temporary files left: {left:?}");
    }

    #[test]
    fn a_missing_apt_get_says_what_to_do_instead() {
        let cache = tempfile::tempdir().unwrap();
        let set = set_of(&[("a.exr", b"a")], "1");
        let tools = Tools {
            apt_get: cache.path().join("no-such-apt-get"),
            ..Tools::default()
        };
        let err = fetch(&set, cache.path(), &tools).unwrap_err();
        let message = err.to_string();
        assert!(matches!(err, AssetError::MissingTool { .. }), "{message}");
        assert!(
            message.contains("no-such-apt-get")
                && message.contains("Debian or Ubuntu")
                && message.contains("/usr/share/t")
                && message.contains(&set.install_dir(cache.path()).display().to_string()),
            "{message}"
        );
    }

    /// The whole path with a real .deb (built with dpkg-deb) that a stub apt-get hands over:
    /// only the listed files are installed, each checked; a package with other bytes is refused
    /// with both versions named.
    #[test]
    fn a_fetched_package_is_unpacked_checked_and_installed() {
        let staging = tempfile::tempdir().unwrap();
        let build = |version: &str, bytes: &[u8]| {
            let root = staging.path().join(format!("root-{version}"));
            let folder = root.join("usr/share/t");
            std::fs::create_dir_all(&folder).unwrap();
            std::fs::create_dir_all(root.join("DEBIAN")).unwrap();
            std::fs::write(
                root.join("DEBIAN/control"),
                format!(
                    "Package: pdhuman-test-data\nVersion: {version}\nArchitecture: all\n\
                     Maintainer: t <t@example.org>\nDescription: test\n"
                ),
            )
            .unwrap();
            std::fs::write(folder.join("a.exr"), bytes).unwrap();
            std::fs::write(folder.join("license.txt"), b"CC0").unwrap();
            std::fs::write(folder.join("unlisted.exr"), b"extra").unwrap();
            std::fs::write(root.join("usr/share/elsewhere.txt"), b"x").unwrap();
            let deb = staging
                .path()
                .join(format!("pdhuman-test-data_{version}_all.deb"));
            let status = Command::new("dpkg-deb")
                .args(["--root-owner-group", "--build"])
                .arg(&root)
                .arg(&deb)
                .stdout(Stdio::null())
                .status()
                .expect("dpkg-deb runs (Debian's dpkg package)");
            assert!(status.success());
            deb
        };
        let good = build("1", b"alpha");
        let other = build("2", b"beta");
        let bin = tempfile::tempdir().unwrap();
        let cache = tempfile::tempdir().unwrap();
        let set = set_of(&[("a.exr", b"alpha"), ("license.txt", b"CC0")], "1");

        let apt = script(bin.path(), "apt-get", &format!("cp '{}' .", good.display()));
        let tools = Tools {
            apt_get: apt,
            ..Tools::default()
        };
        let dir = fetch(&set, cache.path(), &tools).unwrap();
        assert_eq!(dir, set.install_dir(cache.path()));
        let mut names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, ["a.exr", "license.txt"]);
        assert_eq!(
            crate::installed(&set, cache.path()).unwrap(),
            Some(dir.clone())
        );

        let apt = script(
            bin.path(),
            "apt-get",
            &format!("cp '{}' .", other.display()),
        );
        let tools = Tools {
            apt_get: apt,
            ..Tools::default()
        };
        let err = fetch(&set, cache.path(), &tools).unwrap_err();
        let message = err.to_string();
        assert!(matches!(err, AssetError::OtherVersion { .. }), "{message}");
        assert!(
            message.contains("pdhuman-test-data 2") && message.contains("pinned 1"),
            "{message}"
        );
        // The good copy stays installed.
        assert_eq!(crate::installed(&set, cache.path()).unwrap(), Some(dir));
    }
}
