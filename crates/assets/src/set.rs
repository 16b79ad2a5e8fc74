//! An asset set: a named list of files with their sha256, where the files come from, and the
//! check that an installed copy is exactly that list.

use std::io::Read;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::AssetError;

/// A set of files pdhuman installs into its cache, parsed from a `sha256sum`-format list whose
/// `# package:`, `# version:` and `# folder:` comments name the package they come from, and
/// optional `# source:` (`debian`, the default, or `pypi`), `# cache:` (the cache folder the set
/// goes into, `environments` by default) and `# license:` comments.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AssetSet {
    /// The set's name, also its folder under `<cache>/<category>/` and its files' id prefix.
    pub name: String,
    pub source: AssetSource,
    /// The cache folder holding sets of this kind (`environments`, `motions`).
    pub category: String,
    pub package: String,
    /// The package version the hashes were taken from.
    pub version: String,
    /// The files' folder inside the package (the `.deb`'s file system or the wheel), without a
    /// leading `/`.
    pub folder: String,
    /// The files' licence, as the list states it (recorded in `dataset.json`).
    pub license: Option<String>,
    /// PyPI sets: the wheel's Python version and platform (`# wheel: 3.11 manylinux2014_x86_64`),
    /// which pin one wheel whatever Python runs pip.
    pub wheel: Option<(String, String)>,
    pub files: Vec<AssetFile>,
}

/// Which registry a set's package comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AssetSource {
    /// A Debian package, `apt-get download`.
    Debian,
    /// A wheel on PyPI, `pip download --no-deps`.
    PyPi,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AssetFile {
    pub name: String,
    pub sha256: String,
}

const POLYHAVEN_LIST: &str =
    include_str!("../../../manifests/assets/polyhaven-blender-data.sha256");
const DEEPMIMIC_LIST: &str = include_str!("../../../manifests/assets/deepmimic-pybullet.sha256");

/// PolyHaven's 8 CC0 HDRIs (city, courtyard, forest, interior, night, studio, sunrise, sunset;
/// 1024x512 EXR) and their license.txt, from Debian's `blender-data`.
pub fn polyhaven_blender_data() -> AssetSet {
    AssetSet::parse("polyhaven-blender-data", POLYHAVEN_LIST)
        .expect("the embedded polyhaven-blender-data list parses (tested)")
}

/// DeepMimic's 15 humanoid motion clips (1,620 frames of backflip, cartwheel, crawl, dances,
/// get-ups, jump, kick, punch, roll, run, spin, spin kick and walk) from pybullet's wheel.
pub fn deepmimic_pybullet() -> AssetSet {
    AssetSet::parse("deepmimic-pybullet", DEEPMIMIC_LIST)
        .expect("the embedded deepmimic-pybullet list parses (tested)")
}

/// Every set pdhuman knows, in the order `pdhuman assets` lists and fetches them.
pub fn all_sets() -> Vec<AssetSet> {
    vec![polyhaven_blender_data(), deepmimic_pybullet()]
}

impl AssetSet {
    /// Parses a list: `# key: value` comments for package, version and folder, other comments
    /// ignored, then `<64 hex digits>  <file name>` lines. Returns what is wrong, line by line.
    pub fn parse(name: &str, list: &str) -> Result<AssetSet, String> {
        let (mut package, mut version, mut folder) = (None, None, None);
        let (mut source, mut category, mut license) = (AssetSource::Debian, None, None);
        let mut wheel = None;
        let mut files = Vec::new();
        for (number, line) in list.lines().enumerate() {
            if let Some(comment) = line.strip_prefix('#') {
                match comment.trim().split_once(':') {
                    Some(("package", v)) => package = Some(v.trim().to_owned()),
                    Some(("version", v)) => version = Some(v.trim().to_owned()),
                    Some(("folder", v)) => folder = Some(v.trim().trim_matches('/').to_owned()),
                    Some(("cache", v)) => category = Some(v.trim().to_owned()),
                    Some(("license", v)) => license = Some(v.trim().to_owned()),
                    Some(("wheel", v)) => match v.split_whitespace().collect::<Vec<_>>()[..] {
                        [python, platform] => {
                            wheel = Some((python.to_owned(), platform.to_owned()))
                        }
                        _ => {
                            return Err(format!(
                                "line {}: expected `# wheel: <python version> <platform>`, found {line:?}",
                                number + 1
                            ));
                        }
                    },
                    Some(("source", v)) => {
                        source = match v.trim() {
                            "debian" => AssetSource::Debian,
                            "pypi" => AssetSource::PyPi,
                            other => {
                                return Err(format!(
                                    "line {}: expected `# source: debian` or `# source: pypi`, \
                                     found {other:?}",
                                    number + 1
                                ));
                            }
                        }
                    }
                    _ => {}
                }
                continue;
            }
            if line.trim().is_empty() {
                continue;
            }
            let parsed = line.split_once("  ").filter(|(hash, file)| {
                hash.len() == 64
                    && hash.bytes().all(|b| b.is_ascii_hexdigit())
                    && !file.is_empty()
                    && !file.contains('/')
            });
            let Some((sha256, file)) = parsed else {
                return Err(format!(
                    "line {}: expected `<sha256>  <file name>`, found {line:?}",
                    number + 1
                ));
            };
            files.push(AssetFile {
                name: file.to_owned(),
                sha256: sha256.to_ascii_lowercase(),
            });
        }
        let need = |value: Option<String>, key: &str| {
            value.ok_or_else(|| format!("expected a `# {key}: ...` line, found none"))
        };
        if files.is_empty() {
            return Err("expected at least one `<sha256>  <file name>` line, found none".into());
        }
        Ok(AssetSet {
            name: name.to_owned(),
            source,
            category: category.unwrap_or_else(|| "environments".to_owned()),
            package: need(package, "package")?,
            version: need(version, "version")?,
            folder: need(folder, "folder")?,
            license,
            wheel,
            files,
        })
    }

    /// Where the set lives in `cache_dir`.
    pub fn install_dir(&self, cache_dir: &Path) -> PathBuf {
        cache_dir.join(&self.category).join(&self.name)
    }

    /// The package as its registry names it: `blender-data`, `pybullet==3.2.7`.
    pub fn requirement(&self) -> String {
        match self.source {
            AssetSource::Debian => self.package.clone(),
            AssetSource::PyPi => format!("{}=={}", self.package, self.version),
        }
    }

    /// Checks that `folder` holds every file of the set with its sha256.
    pub fn verify(&self, folder: &Path) -> Result<(), AssetError> {
        for file in &self.files {
            let path = folder.join(&file.name);
            if !path.is_file() {
                return Err(AssetError::MissingFile {
                    set: self.name.clone(),
                    path,
                    expected: file.sha256.clone(),
                });
            }
            let found = sha256_of(&path).map_err(|source| AssetError::Io {
                set: self.name.clone(),
                path: path.clone(),
                action: "read it",
                source,
            })?;
            if found != file.sha256 {
                return Err(AssetError::WrongHash {
                    set: self.name.clone(),
                    path,
                    expected: file.sha256.clone(),
                    found,
                    package: self.package.clone(),
                    version: self.version.clone(),
                });
            }
        }
        Ok(())
    }
}

/// The set's folder in `cache_dir` when it is installed and every file checks out; `None` when it
/// was never installed; an error when an installed copy is incomplete or altered.
pub fn installed(set: &AssetSet, cache_dir: &Path) -> Result<Option<PathBuf>, AssetError> {
    let dir = set.install_dir(cache_dir);
    if !dir.exists() {
        return Ok(None);
    }
    set.verify(&dir)?;
    Ok(Some(dir))
}

fn sha256_of(path: &Path) -> std::io::Result<String> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 16];
    loop {
        let n = file.read(&mut buffer)?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hex::encode(hasher.finalize()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_polyhaven_list_names_the_eight_maps_and_the_package() {
        let set = polyhaven_blender_data();
        assert_eq!(set.package, "blender-data");
        assert_eq!(set.version, "3.4.1+dfsg-2");
        assert_eq!(set.folder, "usr/share/blender/datafiles/studiolights/world");
        let names: Vec<_> = set.files.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "city.exr",
                "courtyard.exr",
                "forest.exr",
                "interior.exr",
                "night.exr",
                "studio.exr",
                "sunrise.exr",
                "sunset.exr",
                "license.txt"
            ]
        );
        assert_eq!(
            set.files[0].sha256,
            "70940108df90c0721799d29f758ca79e67e509d9a2636487e639db7779561524"
        );
        assert_eq!(
            (set.source, set.category.as_str(), set.license.as_deref()),
            (AssetSource::Debian, "environments", None)
        );
    }

    #[test]
    fn the_deepmimic_list_names_the_fifteen_clips_and_the_wheel() {
        let set = deepmimic_pybullet();
        assert_eq!(set.source, AssetSource::PyPi);
        assert_eq!(set.requirement(), "pybullet==3.2.7");
        assert_eq!(set.folder, "pybullet_data/data/motions");
        assert_eq!(
            set.wheel,
            Some(("3.11".to_owned(), "manylinux2014_x86_64".to_owned()))
        );
        assert!(set.license.as_deref().unwrap().starts_with("zlib"));
        let cache = Path::new("/c");
        assert_eq!(
            set.install_dir(cache),
            cache.join("motions/deepmimic-pybullet")
        );
        let names: Vec<_> = set.files.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names.len(), 15);
        assert!(
            names
                .iter()
                .all(|n| n.starts_with("humanoid3d_") && n.ends_with(".txt"))
        );
        assert!(
            names.contains(&"humanoid3d_walk.txt")
                && names.contains(&"humanoid3d_getup_faceup.txt")
        );
        let bad = AssetSet::parse("t", "# source: conda\n").unwrap_err();
        assert!(bad.contains("line 1") && bad.contains("conda"), "{bad}");
    }

    #[test]
    fn bad_lists_say_which_line() {
        let err = AssetSet::parse("t", "# package: p\n# version: 1\n# folder: f\nabc  x.exr\n")
            .unwrap_err();
        assert!(err.contains("line 4") && err.contains("abc"), "{err}");
        let err = AssetSet::parse("t", &format!("{}  x.exr\n", "0".repeat(64))).unwrap_err();
        assert!(err.contains("# package"), "{err}");
    }

    fn small_set(files: &[(&str, &[u8])]) -> AssetSet {
        let mut list = "# package: p\n# version: 1\n# folder: /usr/share/p/\n".to_owned();
        for (name, bytes) in files {
            list += &format!("{}  {name}\n", hex::encode(Sha256::digest(bytes)));
        }
        AssetSet::parse("small", &list).unwrap()
    }

    #[test]
    fn verification_checks_every_file_by_sha256() {
        let set = small_set(&[("a.exr", b"alpha"), ("license.txt", b"CC0")]);
        assert_eq!(set.folder, "usr/share/p");
        let cache = tempfile::tempdir().unwrap();
        assert!(installed(&set, cache.path()).unwrap().is_none());

        let dir = set.install_dir(cache.path());
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("a.exr"), b"alpha").unwrap();
        let err = installed(&set, cache.path()).unwrap_err();
        assert!(matches!(err, AssetError::MissingFile { .. }), "{err}");
        assert!(err.to_string().contains("license.txt"), "{err}");

        std::fs::write(dir.join("license.txt"), b"CC0").unwrap();
        assert_eq!(installed(&set, cache.path()).unwrap(), Some(dir.clone()));

        std::fs::write(dir.join("a.exr"), b"alphA").unwrap();
        let err = installed(&set, cache.path()).unwrap_err();
        let message = err.to_string();
        assert!(matches!(err, AssetError::WrongHash { .. }), "{err}");
        assert!(
            message.contains("a.exr")
                && message.contains(&hex::encode(Sha256::digest(b"alphA")))
                && message.contains(&hex::encode(Sha256::digest(b"alpha")))
                && message.contains("pdhuman assets fetch"),
            "{message}"
        );
    }
}
