//! Properties of the built open body: joints, regressor, heights, T-pose, orientation, determinism, and
//! the wheel/cache API. Needs the anny 0.6.2 wheel (PDHUMAN_ANNY_WHEEL, else
//! ~/.cache/pdhuman/anny-0.6.2-py3-none-any.whl).

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::wheel_path;
use pdhuman_body::{BodyModel, NUM_BODY_JOINTS};
use pdhuman_openbody::{
    OPEN_BODY_FILE, OpenBody, OpenBodyError, Wheel, ensure_open_body, resolve_wheel,
};

struct Fixture {
    body: OpenBody,
    model: BodyModel,
    /// The same model built a second time, through `ensure_open_body`.
    cached_file: PathBuf,
    _cache: tempfile::TempDir,
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let start = std::time::Instant::now();
        let body =
            pdhuman_openbody::build_open_body(&wheel_path(), &mut |line| eprintln!("{line}"))
                .unwrap();
        eprintln!(
            "open body built in {:.2} s: {:#?}",
            start.elapsed().as_secs_f64(),
            body.report
        );
        let model = body.to_body_model().unwrap();
        let cache = tempfile::tempdir().unwrap();
        let cached_file = ensure_open_body(cache.path(), Some(&wheel_path()), &mut |_| {}).unwrap();
        Fixture {
            body,
            model,
            cached_file,
            _cache: cache,
        }
    })
}

fn y_extent(vertices: &[[f64; 3]]) -> f64 {
    let (lo, hi) = vertices
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v[1]), hi.max(v[1]))
        });
    hi - lo
}

#[test]
fn joints_lie_inside_the_body_and_the_regressor_reproduces_them() {
    let fixture = fixture();
    let template = fixture.model.v_template();
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in template {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let joints = fixture.model.rest_joints(&[0.0; 10]).unwrap();
    for (j, joint) in joints.iter().enumerate() {
        assert!(
            (0..3).all(|k| lo[k] < joint[k] && joint[k] < hi[k]),
            "joint {j} {joint:?} outside {lo:?}..{hi:?}"
        );
    }
    let report = &fixture.body.report;
    eprintln!(
        "joint regressor max error: {:.3} mm held out, {:.3} mm training",
        1e3 * report.regressor_held_out_max_error,
        1e3 * report.regressor_training_max_error
    );
    assert!(report.regressor_held_out_max_error < 1e-3, "{report:?}");
    // Weights sum to 1 (up to the round-off of the null-space projection, ~1e-9).
    for j in 0..NUM_BODY_JOINTS {
        let sum: f64 = fixture.body.parts.j_regressor[j]
            .iter()
            .map(|(_, w)| w)
            .sum();
        assert!((sum - 1.0).abs() < 1e-6, "joint {j} weights sum to {sum}");
    }
}

#[test]
fn first_component_keeps_heights_adult() {
    let model = &fixture().model;
    let mut heights = Vec::new();
    for beta in [-2.0, 0.0, 2.0] {
        let mut betas = [0.0; 10];
        betas[0] = beta;
        let height = y_extent(&model.shaped_vertices(&betas).unwrap());
        eprintln!("height at beta0 = {beta:+}: {height:.3} m");
        assert!((1.4..=2.1).contains(&height), "beta0 {beta}: {height} m");
        heights.push(height);
    }
    assert!(
        heights[0] < heights[1] && heights[1] < heights[2],
        "a positive beta0 makes the body taller: {heights:?}"
    );
    let explained: f64 = fixture().body.report.explained_variance.iter().sum();
    assert!(explained > 0.99, "10 components explain {explained}");
}

#[test]
fn template_is_a_t_pose_facing_plus_z_with_its_left_at_plus_x() {
    let model = &fixture().model;
    let joints = model.rest_joints(&[0.0; 10]).unwrap();
    let direction = |from: usize, to: usize| {
        let d: Vec<f64> = (0..3).map(|k| joints[to][k] - joints[from][k]).collect();
        let norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        [d[0] / norm, d[1] / norm, d[2] / norm]
    };
    // Shoulder -> wrist and shoulder -> hand are horizontal, outward.
    for (shoulder, wrist, hand, sign) in [(16, 20, 22, 1.0), (17, 21, 23, -1.0)] {
        for end in [wrist, hand] {
            let d = direction(shoulder, end);
            assert!(
                d[1].abs() < 0.05 && sign * d[0] > 0.99,
                "arm {shoulder}->{end} direction {d:?}"
            );
        }
    }
    // Left joints at +X.
    // (The collars sit 2.3 cm either side of the sternum.)
    for (left, right) in [(1, 2), (13, 14), (16, 17), (20, 21)] {
        assert!(
            joints[left][0] > 0.01 && joints[right][0] < -0.01,
            "joints {left}/{right}"
        );
    }
    // Facing +Z: toes ahead of the ankles, and the eyes (the non-skin vertices above the neck) ahead of the head joint.
    for (ankle, foot) in [(7, 10), (8, 11)] {
        assert!(
            joints[foot][2] > joints[ankle][2] + 0.05,
            "foot {foot} is not ahead of ankle {ankle}"
        );
    }
    let template = model.v_template();
    let head = joints[15];
    let frontmost = template
        .iter()
        .filter(|v| v[1] > head[1])
        .map(|v| v[2])
        .fold(f64::NEG_INFINITY, f64::max);
    let backmost = template
        .iter()
        .filter(|v| v[1] > head[1])
        .map(|v| v[2])
        .fold(f64::INFINITY, f64::min);
    assert!(
        frontmost - head[2] > head[2] - backmost,
        "the face (nose) must be the far side along +Z"
    );
    // Up is +Y: the head is above the pelvis, the feet below.
    assert!(joints[15][1] > joints[0][1] + 0.4 && joints[7][1] < joints[0][1] - 0.6);
}

#[test]
fn building_twice_gives_identical_bytes() {
    let fixture = fixture();
    let dir = tempfile::tempdir().unwrap();
    let again = dir.path().join("again.npz");
    fixture.body.save_npz(&again).unwrap();
    let first = std::fs::read(&fixture.cached_file).unwrap();
    assert!(first == std::fs::read(&again).unwrap(), "two builds differ");
    assert_eq!(fixture.cached_file.file_name().unwrap(), OPEN_BODY_FILE);
    // The saved file is a valid SMPL-format model for the body crate.
    let loaded = BodyModel::load(&fixture.cached_file).unwrap();
    assert_eq!(
        (
            loaded.num_vertices(),
            loaded.num_faces(),
            loaded.num_betas()
        ),
        (13_718, 27_420, 10)
    );
    assert!(
        loaded
            .extra("tex_face")
            .is_some_and(|m| m.width == 512 && m.height == 512)
    );
    assert!(!loaded.has_pose_blend_shapes());
}

#[test]
fn ensure_reuses_the_cached_file() {
    let fixture = fixture();
    let modified = std::fs::metadata(&fixture.cached_file)
        .unwrap()
        .modified()
        .unwrap();
    let cache = fixture.cached_file.parent().unwrap();
    // A wheel path that does not exist proves nothing is rebuilt: the cached file is returned first.
    let again =
        ensure_open_body(cache, Some(Path::new("/nonexistent/anny.whl")), &mut |_| {}).unwrap();
    assert_eq!(again, fixture.cached_file);
    assert_eq!(
        std::fs::metadata(&again).unwrap().modified().unwrap(),
        modified
    );
}

#[test]
fn resolve_wheel_prefers_the_explicit_path_then_the_cache() {
    let wheel = wheel_path();
    assert_eq!(
        resolve_wheel(Some(&wheel), Path::new("/nonexistent")).unwrap(),
        wheel
    );
    let missing =
        resolve_wheel(Some(Path::new("/nonexistent/anny.whl")), Path::new("/tmp")).unwrap_err();
    assert!(
        missing.to_string().contains("/nonexistent/anny.whl"),
        "{missing}"
    );
    if std::env::var_os("PDHUMAN_ANNY_WHEEL").is_none() {
        let cache = tempfile::tempdir().unwrap();
        let cached = cache.path().join(pdhuman_openbody::WHEEL_FILE_NAME);
        std::fs::write(&cached, b"placeholder").unwrap();
        assert_eq!(resolve_wheel(None, cache.path()).unwrap(), cached);
    }
}

#[test]
fn wrong_and_truncated_wheels_are_named_in_the_error() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("not-a-wheel.whl");
    std::fs::write(&text, b"hello").unwrap();
    let error = Wheel::open(&text).unwrap_err();
    assert!(
        matches!(error, OpenBodyError::NotAZip { .. })
            && error.to_string().contains("not-a-wheel.whl"),
        "{error}"
    );

    let bytes = std::fs::read(wheel_path()).unwrap();
    let truncated = dir.path().join("truncated.whl");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let error = pdhuman_openbody::build_open_body(&truncated, &mut |_| {}).unwrap_err();
    assert!(error.to_string().contains("truncated.whl"), "{error}");

    // A zip with the right METADATA but no data: the missing member is named.
    let hollow = dir.path().join("hollow.whl");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&hollow).unwrap());
    zip.start_file(
        "anny-0.6.2.dist-info/METADATA",
        zip::write::SimpleFileOptions::default(),
    )
    .unwrap();
    zip.write_all(b"Metadata-Version: 2.1\nName: anny\nVersion: 0.6.2\n")
        .unwrap();
    zip.finish().unwrap();
    let error = pdhuman_openbody::build_open_body(&hollow, &mut |_| {}).unwrap_err();
    assert!(
        matches!(error, OpenBodyError::MissingMember { .. }),
        "{error}"
    );
    assert!(
        error.to_string().contains("hollow.whl") && error.to_string().contains("anny/data/"),
        "{error}"
    );

    // Another package's wheel (wrong version) is refused by its METADATA.
    let other = dir.path().join("other.whl");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&other).unwrap());
    zip.start_file(
        "anny-0.6.2.dist-info/METADATA",
        zip::write::SimpleFileOptions::default(),
    )
    .unwrap();
    zip.write_all(b"Name: anny\nVersion: 0.5.0\n").unwrap();
    zip.finish().unwrap();
    let error = Wheel::open(&other).unwrap_err();
    assert!(
        error.to_string().contains("0.5.0") && error.to_string().contains("METADATA"),
        "{error}"
    );
}

/// The landmarks and regressed joints of the template and of a shaped body, where anatomy puts them
/// (SMPL's frame: +Y up, +Z forward, +X the body's left), and equal to the SMPL joints that both
/// conventions share.
#[test]
fn keypoints_sit_where_their_names_say_on_every_shape() {
    let fixture = fixture();
    let keypoints = &fixture.body.keypoints;
    for betas in [
        vec![0.0; 10],
        vec![2.0, -1.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ] {
        let posed = fixture
            .model
            .forward(&pdhuman_body::SmplParams {
                betas: betas.clone(),
                ..Default::default()
            })
            .unwrap();
        let j = &posed.joints;
        let k: Vec<[f64; 3]> = keypoints
            .smpl_54(&posed.vertices, j)
            .into_iter()
            .map(Option::unwrap)
            .collect();
        let h36m = keypoints.h36m(&posed.vertices).unwrap();
        let [x, y, z] = [0, 1, 2];
        let at = |name: &str| {
            let names = pdhuman_body::LANDMARK_NAMES
                .iter()
                .chain(&pdhuman_body::EXTRA_JOINT_NAMES);
            k[24 + names.clone().position(|n| *n == name).unwrap()]
        };
        let context = format!("betas {betas:?}");
        let (head, neck) = (j[15], j[12]);
        let nose = at("nose");
        assert!(
            nose[z] > head[z] + 0.05 && nose[x].abs() < 0.01,
            "{context}: nose {nose:?}"
        );
        for (eye, ear, sign) in [
            ("left_eye", "left_ear", 1.0),
            ("right_eye", "right_ear", -1.0),
        ] {
            let (eye, ear) = (at(eye), at(ear));
            assert!(
                sign * eye[x] > 0.01 && eye[y] > nose[y],
                "{context}: eye {eye:?}"
            );
            assert!(
                sign * ear[x] > sign * eye[x] + 0.03 && ear[z] < eye[z],
                "{context}: ear {ear:?}"
            );
        }
        for (side, sign, ankle, hand) in [("left", 1.0, j[7], j[22]), ("right", -1.0, j[8], j[23])]
        {
            let (big, small, heel) = (
                at(&format!("{side}_bigtoe")),
                at(&format!("{side}_smalltoe")),
                at(&format!("{side}_heel")),
            );
            assert!(
                big[z] > ankle[z] + 0.1 && small[z] > ankle[z] + 0.05,
                "{context}: toes {big:?} {small:?}"
            );
            assert!(
                sign * big[x] < sign * small[x],
                "{context}: big toe lateral of the small toe"
            );
            assert!(
                heel[z] < ankle[z] && heel[y] < ankle[y],
                "{context}: heel {heel:?}"
            );
            for finger in ["index", "middle", "ring", "pinky"] {
                let tip = at(&format!("{side}_{finger}"));
                assert!(
                    sign * tip[x] > sign * hand[x] + 0.03,
                    "{context}: {side} {finger} tip {tip:?}"
                );
            }
            let thumb = at(&format!("{side}_thumb"));
            assert!(
                sign * thumb[x] > sign * j[if sign > 0.0 { 20 } else { 21 }][x]
                    && thumb[z] > hand[z],
                "{context}: thumb {thumb:?}"
            );
        }
        let headtop = at("headtop");
        assert!(
            headtop[y] > head[y] + 0.08,
            "{context}: headtop {headtop:?}"
        );
        let jaw = at("jaw_extra");
        assert!(
            jaw[y] < nose[y] && jaw[y] > neck[y] - 0.03 && jaw[z] > neck[z] + 0.05,
            "{context}: jaw {jaw:?} nose {nose:?} neck {neck:?}"
        );
        let pelvis = at("pelvis_extra");
        assert!(
            distance(pelvis, j[0]) < 0.03,
            "{context}: pelvis_extra {pelvis:?} vs pelvis {:?}",
            j[0]
        );
        let thorax = at("thorax_extra");
        assert!(
            thorax[y] > j[9][y] - 0.05 && thorax[y] < neck[y] + 0.05,
            "{context}: thorax {thorax:?}"
        );
        // The joints both conventions share are the SMPL joints themselves.
        for (name, joint) in [("right_hip_extra", 2), ("left_hip_extra", 1)] {
            assert!(distance(at(name), j[joint]) < 1e-9, "{context}: {name}");
        }
        for (h, joint) in [
            (1, 1),
            (2, 4),
            (3, 7),
            (4, 2),
            (5, 5),
            (6, 8),
            (11, 16),
            (12, 18),
            (13, 20),
            (14, 17),
            (15, 19),
            (16, 21),
        ] {
            assert!(distance(h36m[h], j[joint]) < 1e-9, "{context}: h36m {h}");
        }
        assert!(distance(h36m[0], pelvis) < 1e-9 && distance(h36m[10], headtop) < 1e-9);
    }
    // The cached file carries them, and the body crate reads them back.
    let cached = BodyModel::load(&fixture.cached_file).unwrap();
    let loaded = pdhuman_body::BodyKeypoints::load(&fixture.cached_file, &cached).unwrap();
    assert_eq!(loaded.landmarks, keypoints.landmarks);
    assert!(loaded.extra.is_some() && loaded.h36m.is_some());
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}
