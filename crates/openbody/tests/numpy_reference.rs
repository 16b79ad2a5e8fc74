//! Cross-checks against the numpy spec of Anny (tests/numpy_reference/anny_numpy_ref.py): topology,
//! rest and posed vertices of the Rust port, and the built open body's template.
//!
//! Needs the anny 0.6.2 wheel (PDHUMAN_ANNY_WHEEL, else ~/.cache/pdhuman/anny-0.6.2-py3-none-any.whl)
//! and python3 with numpy. The python side runs once per test binary (about 15 s).

mod common;

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

use common::wheel_path;
use nalgebra::{Matrix4, Rotation3, Vector3};
use pdhuman_openbody::{AnnyModel, Phenotype, Wheel};
use pdhuman_pyio::NpzReader;
use rand::{Rng, SeedableRng};

struct Case {
    name: &'static str,
    phenotype: Phenotype,
    pose: Option<Vec<Matrix4<f64>>>,
}

struct Fixture {
    model: AnnyModel,
    cases: Vec<Case>,
    reference: std::sync::Mutex<NpzReader>,
    report: serde_json::Value,
    _dir: tempfile::TempDir,
}

/// The open body's template phenotype, Anny's neutral body and two phenotypes from a seeded generator.
fn phenotypes(template: Phenotype) -> [(&'static str, Phenotype); 4] {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut draw = || Phenotype::from_array(std::array::from_fn(|_| rng.random::<f64>()));
    [
        ("template", template),
        ("neutral", Phenotype::NEUTRAL),
        ("random_a", draw()),
        ("random_b", draw()),
    ]
}

/// Random rotations up to 0.6 rad about random axes on every bone, and a root offset.
fn random_pose(bones: usize) -> Vec<Matrix4<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    (0..bones)
        .map(|j| {
            let axis = Vector3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            );
            let angle = 0.6 * rng.random::<f64>();
            let mut m = Rotation3::from_scaled_axis(axis.normalize() * angle).to_homogeneous();
            if j == 0 {
                m[(0, 3)] = 0.1;
                m[(2, 3)] = 0.9;
            }
            m
        })
        .collect()
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let wheel_path = wheel_path();
        let wheel = Wheel::open(&wheel_path).unwrap();
        let model = AnnyModel::load(&wheel, 0.0, 1.0, &mut |_| {}).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let body = pdhuman_openbody::build_open_body(&wheel_path, &mut |_| {}).unwrap();
        let model_path = dir.path().join(pdhuman_openbody::OPEN_BODY_FILE);
        body.save_npz(&model_path).unwrap();
        let mut cases = Vec::new();
        let t_posed = ["template_t", "neutral_t", "random_a_t", "random_b_t"];
        for ((name, phenotype), t_name) in phenotypes(body.phenotype).into_iter().zip(t_posed) {
            cases.push(Case {
                name,
                phenotype,
                pose: None,
            });
            cases.push(Case {
                name: t_name,
                phenotype,
                pose: Some(body.tpose_deltas.clone()),
            });
        }
        let random_a = phenotypes(body.phenotype)[2].1;
        let pose = Some(random_pose(model.bone_count()));
        cases.push(Case {
            name: "random_a_posed",
            phenotype: random_a,
            pose,
        });
        let json_cases: Vec<serde_json::Value> = cases
            .iter()
            .map(|case| {
                let phenotype: serde_json::Map<String, serde_json::Value> = Phenotype::LABELS
                    .iter()
                    .zip(case.phenotype.to_array())
                    .map(|(k, v)| (k.to_string(), v.into()))
                    .collect();
                let pose = case.pose.as_ref().map(|pose| {
                    pose.iter()
                        .map(|m| {
                            (0..4)
                                .map(|r| (0..4).map(|c| m[(r, c)]).collect::<Vec<_>>())
                                .collect::<Vec<_>>()
                        })
                        .collect::<Vec<_>>()
                });
                serde_json::json!({"name": case.name, "phenotype": phenotype, "pose": pose})
            })
            .collect();
        let cases_path = dir.path().join("cases.json");
        std::fs::write(
            &cases_path,
            serde_json::json!({ "cases": json_cases }).to_string(),
        )
        .unwrap();
        let out = dir.path().join("ref.npz");
        let script = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/numpy_reference/check_open_body.py");
        let status = Command::new("python3")
            .arg(&script)
            .arg("--wheel")
            .arg(&wheel_path)
            .arg("--cases")
            .arg(&cases_path)
            .arg("--out")
            .arg(&out)
            .arg("--model")
            .arg(&model_path)
            .arg("--report")
            .arg(dir.path().join("report.json"))
            .status()
            .expect("python3 must be installed (with numpy) for the numpy cross-check");
        assert!(status.success(), "{} failed: {status}", script.display());
        let reference = std::sync::Mutex::new(NpzReader::open(&out).unwrap());
        let report_bytes = std::fs::read(dir.path().join("report.json")).unwrap();
        let report = serde_json::from_slice(&report_bytes).unwrap();
        Fixture {
            model,
            cases,
            reference,
            report,
            _dir: dir,
        }
    })
}

fn reference_f64(name: &str) -> (Vec<usize>, Vec<f64>) {
    let array = fixture().reference.lock().unwrap().get(name).unwrap();
    (array.shape().to_vec(), array.to_f64().unwrap())
}

fn reference_i64(name: &str) -> Vec<i64> {
    fixture()
        .reference
        .lock()
        .unwrap()
        .get(name)
        .unwrap()
        .to_i64()
        .unwrap()
}

fn max_abs_difference(ours: &[[f64; 3]], theirs: &[f64]) -> f64 {
    assert_eq!(ours.len() * 3, theirs.len());
    ours.iter()
        .flatten()
        .zip(theirs)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn topology_equals_the_numpy_spec() {
    let topology = &fixture().model.topology;
    assert_eq!(topology.template.len(), 13_718);
    assert_eq!(topology.triangles.len(), 27_420);
    let faces: Vec<i64> = topology
        .triangles
        .iter()
        .flatten()
        .map(|&v| i64::from(v))
        .collect();
    assert_eq!(
        faces,
        reference_i64("faces"),
        "triangle list differs from the spec"
    );
    let face_uv: Vec<i64> = topology
        .uv_triangles
        .iter()
        .flatten()
        .map(|&v| i64::from(v))
        .collect();
    assert_eq!(face_uv, reference_i64("face_uv"));
    let (_, uv) = reference_f64("uv");
    assert_eq!(
        topology.uvs.iter().flatten().copied().collect::<Vec<_>>(),
        uv
    );
    let (_, template) = reference_f64("template");
    assert_eq!(
        topology
            .template
            .iter()
            .flatten()
            .copied()
            .collect::<Vec<_>>(),
        template,
        "template not bit-identical"
    );
    let base: Vec<i64> = topology
        .base_vertex_indices
        .iter()
        .map(|&v| i64::from(v))
        .collect();
    assert_eq!(base, reference_i64("base_mesh_vertex_indices"));
}

#[test]
fn rest_and_posed_vertices_match_the_numpy_spec() {
    let fixture = fixture();
    for case in &fixture.cases {
        let rest = fixture.model.rest(&case.phenotype).unwrap();
        let pose = case
            .pose
            .clone()
            .unwrap_or_else(|| fixture.model.identity_pose());
        let posed = fixture.model.pose(&rest, &pose).unwrap();
        let rest_error = max_abs_difference(
            &rest.vertices,
            &reference_f64(&format!("{}_rest", case.name)).1,
        );
        let posed_error = max_abs_difference(
            &posed.vertices,
            &reference_f64(&format!("{}_vertices", case.name)).1,
        );
        let (_, frames) = reference_f64(&format!("{}_bone_poses", case.name));
        let frame_error = posed
            .bone_poses
            .iter()
            .enumerate()
            .flat_map(|(j, m)| (0..16).map(move |k| (j, k, m[(k / 4, k % 4)])))
            .map(|(j, k, ours)| (ours - frames[j * 16 + k]).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{}: rest {rest_error:.2e} m, posed {posed_error:.2e} m, bone frames {frame_error:.2e}",
            case.name
        );
        assert!(
            rest_error < 1e-5 && posed_error < 1e-5 && frame_error < 1e-5,
            "{}",
            case.name
        );
    }
}

#[test]
fn built_template_is_the_spec_body_at_the_stored_phenotype_and_t_pose() {
    let report = &fixture().report;
    eprintln!("numpy check of the built model: {report:#}");
    let error = report["v_template_max_error_m"].as_f64().unwrap();
    // v_template is stored as float32, like SMPL's own files (about 6e-8 m of rounding at 1 m).
    assert!(
        error < 1e-5,
        "v_template is {error} m from the numpy forward pass"
    );
    for key in [
        "faces_equal",
        "ft_equal",
        "bone_labels_equal",
        "posedirs_all_zero",
    ] {
        assert_eq!(report[key], true, "{key}");
    }
    assert!(
        report["vt_max_error"].as_f64().unwrap() < 1e-7,
        "vt is stored as float32"
    );
    assert_eq!(report["shapedirs_shape"], serde_json::json!([13718, 3, 10]));
}
