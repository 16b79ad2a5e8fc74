//! Building the open body: Anny bodies sampled from the phenotype calibration, converted to SMPL's
//! conventions, and turned into a template, a PCA shape space, merged weights and a joint regressor.

use std::io::Cursor;
use std::path::Path;

use nalgebra::Matrix4;
use pdhuman_body::{BodyKeypoints, BodyModel, BodyModelParts, Gender, SMPL_PARENTS, Uvs};
use pdhuman_pyio::{Compression, NpyArray, NpzReader, NpzWriter, Origin};
use rand::SeedableRng;
use rayon::prelude::*;

use crate::anny::AnnyModel;
use crate::calibration::Calibration;
use crate::convert::{
    bone_segments, joint_bone_indices, merge_weights, smpl_joints, to_smpl, tpose_deltas,
};
use crate::error::OpenBodyError;
use crate::landmarks::{TemplateAnatomy, open_body_keypoints};
use crate::pca::principal_components;
use crate::phenotype::Phenotype;
use crate::regressor::{Sample, max_error, solve, supports};
use crate::textures::load_textures;
use crate::wheel::Wheel;

/// Number of shape components, as SMPL's 10 betas.
pub const NUM_BETAS: usize = 10;
/// Adults only: the calibration's ages in years.
pub const YEARS: (f64, f64) = (18.0, 80.0);
/// Bodies the PCA and the regressor are fitted on, and bodies held out to measure the regressor.
pub const TRAINING_SAMPLES: usize = 300;
pub const HELD_OUT_SAMPLES: usize = 100;
/// Seed of the ChaCha8 stream the phenotypes are drawn from (training first, then held out).
pub const SEED: u64 = 0x6f70_656e_626f_6479;

/// The built model plus what is needed to reproduce and judge it.
#[derive(Clone, Debug)]
pub struct OpenBody {
    pub parts: BodyModelParts,
    /// The phenotype of the template (the mean of the training phenotypes).
    pub phenotype: Phenotype,
    /// The `local-ref` deltas (Anny's frame) that pose the template into the T-pose, one per bone.
    pub tpose_deltas: Vec<Matrix4<f64>>,
    pub bone_labels: Vec<String>,
    /// The landmark vertices and the extra and H36M regressors (`crate::landmarks`).
    pub keypoints: BodyKeypoints,
    pub report: BuildReport,
}

/// Figures of merit of a build.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildReport {
    /// Largest joint-regressor error over the held-out bodies (m).
    pub regressor_held_out_max_error: f64,
    /// Largest joint-regressor error over the training bodies (m).
    pub regressor_training_max_error: f64,
    /// Fraction of the training bodies' variance each component explains.
    pub explained_variance: Vec<f64>,
    /// Where the training bodies' mean lies in beta units (the PCA is centred on it, the template is the
    /// mean phenotype's body).
    pub sample_mean_betas: Vec<f64>,
}

/// Builds the open body from the anny wheel at `wheel`. `progress` gets one line per stage.
pub fn build_open_body(
    wheel: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<OpenBody, OpenBodyError> {
    let wheel = Wheel::open(wheel)?;
    let calibration = Calibration::load(&wheel)?;
    let ages = (calibration.anny_age(YEARS.0), calibration.anny_age(YEARS.1));
    let model = AnnyModel::load(&wheel, ages.0, ages.1, progress)?;

    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(SEED);
    let phenotypes = (0..TRAINING_SAMPLES + HELD_OUT_SAMPLES)
        .map(|_| calibration.sample(&mut rng, YEARS))
        .collect::<Result<Vec<_>, _>>()?;
    let mut mean = [0.0; 6];
    for phenotype in &phenotypes[..TRAINING_SAMPLES] {
        for (m, v) in mean.iter_mut().zip(phenotype.to_array()) {
            *m += v / TRAINING_SAMPLES as f64;
        }
    }
    let phenotype = Phenotype::from_array(mean);
    let rest = model.rest(&phenotype)?;
    let tpose = tpose_deltas(&model, &rest)?;
    let joint_bones = joint_bone_indices(&model)?;
    let posed = model.pose(&rest, &tpose)?;
    let template: Vec<[f64; 3]> = posed
        .vertices
        .iter()
        .map(|p| to_smpl(&(*p).into()))
        .collect();
    let template_joints = smpl_joints(&posed.bone_poses, &joint_bones);
    progress(&format!("template: phenotype {mean:.3?}, T-posed"));

    let bodies = phenotypes
        .par_iter()
        .map(|p| -> Result<_, OpenBodyError> {
            let posed = model.forward(p, &tpose)?;
            let vertices: Vec<[f64; 3]> = posed
                .vertices
                .iter()
                .map(|v| to_smpl(&(*v).into()))
                .collect();
            Ok((vertices, smpl_joints(&posed.bone_poses, &joint_bones)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    progress(&format!(
        "sampled {} adult bodies ({}-{} years)",
        bodies.len(),
        YEARS.0,
        YEARS.1
    ));

    let segments = bone_segments(&model)?;
    let weights = merge_weights(&model.rig.weights, &segments);
    let samples: Vec<Sample<'_>> = bodies
        .iter()
        .map(|(vertices, joints)| Sample { vertices, joints })
        .collect();
    let (training, held_out) = samples.split_at(TRAINING_SAMPLES);
    let support = supports(&template, &template_joints, &weights, &model.topology.skin);
    let template_sample = Sample {
        vertices: &template,
        joints: &template_joints,
    };
    let j_regressor = solve(&support, &template_sample, training)?;
    let report_errors = (
        max_error(&j_regressor, training),
        max_error(&j_regressor, held_out),
    );
    progress(&format!(
        "joint regressor: max error {:.2} mm on training bodies, {:.2} mm held out",
        1e3 * report_errors.0,
        1e3 * report_errors.1
    ));

    let flat: Vec<Vec<f64>> = bodies[..TRAINING_SAMPLES]
        .iter()
        .map(|(v, _)| v.as_flattened().to_vec())
        .collect();
    let flat_template = template.as_flattened();
    let centroid = centroid(&template);
    let centred_template: Vec<f64> = template
        .iter()
        .flat_map(|p| (0..3).map(move |k| p[k] - centroid[k]))
        .collect();
    let space = principal_components(&flat, NUM_BETAS, &centred_template)?;
    let vertex_count = template.len();
    let mut shapedirs = vec![0.0; vertex_count * 3 * NUM_BETAS];
    for (k, (component, sigma)) in space.components.iter().zip(&space.std_devs).enumerate() {
        for (i, c) in component.iter().enumerate() {
            shapedirs[i * NUM_BETAS + k] = c * sigma;
        }
    }
    let offset: Vec<f64> = space
        .mean
        .iter()
        .zip(flat_template)
        .map(|(m, t)| m - t)
        .collect();
    let sample_mean_betas: Vec<f64> = space
        .components
        .iter()
        .zip(&space.std_devs)
        .map(|(c, s)| crate::pca::dot(c, &offset) / s)
        .collect();
    progress(&format!(
        "shape space: {NUM_BETAS} components explain {:.1} % of the variance",
        100.0 * space.explained.iter().sum::<f64>()
    ));

    let keypoints = open_body_keypoints(&TemplateAnatomy {
        vertices: &template,
        skin: &model.topology.skin,
        weights: &weights,
        model: &model,
        joints: &template_joints,
        j_regressor: &j_regressor,
    })?;
    progress("keypoints: 21 landmark vertices, 9 extra and 17 H36M joint regressors");

    let extras = load_textures(&wheel)?.into_iter().collect();
    let parts = BodyModelParts {
        v_template: template,
        faces: model.topology.triangles.clone(),
        uvs: Some(Uvs {
            vt: model.topology.uvs.clone(),
            ft: model.topology.uv_triangles.clone(),
        }),
        parents: SMPL_PARENTS,
        shapedirs,
        num_betas: NUM_BETAS,
        posedirs: None,
        j_regressor,
        weights,
        gender: Gender::Neutral,
        extras,
    };
    let report = BuildReport {
        regressor_held_out_max_error: report_errors.1,
        regressor_training_max_error: report_errors.0,
        explained_variance: space.explained,
        sample_mean_betas,
    };
    Ok(OpenBody {
        parts,
        phenotype,
        tpose_deltas: tpose,
        bone_labels: model.rig.labels.clone(),
        keypoints,
        report,
    })
}

fn centroid(points: &[[f64; 3]]) -> [f64; 3] {
    let mut c = [0.0; 3];
    for p in points {
        for k in 0..3 {
            c[k] += p[k] / points.len() as f64;
        }
    }
    c
}

/// Where the model came from, in the body crate's error messages.
pub const ORIGIN: &str = "open body (built from the anny 0.6.2 wheel)";

impl OpenBody {
    /// The validated SMPL-format model.
    pub fn to_body_model(&self) -> Result<BodyModel, OpenBodyError> {
        Ok(BodyModel::from_parts(ORIGIN, self.parts.clone())?)
    }

    /// Writes the model as the body crate writes SMPL-format `.npz` files, plus `anny_phenotype` (6,),
    /// `anny_tpose_deltas` (bones, 4, 4) and `anny_bone_labels` (bones,) so that external checks can
    /// reproduce the template, and the keypoint arrays ([`BodyKeypoints::arrays`]). Written to `<path>.<pid>.tmp` and renamed; identical builds give identical bytes.
    pub fn save_npz(&self, path: &Path) -> Result<(), OpenBodyError> {
        let write_error = |source| OpenBodyError::Write {
            path: path.to_path_buf(),
            source: Box::new(source),
        };
        // Temporary names carry the process id: two processes that build the open body into one
        // cache at once (parallel tests on a fresh machine) must not remove each other's files.
        // Both write the same bytes, so whichever rename lands last leaves the same file.
        let pid = std::process::id();
        let staging = with_suffix(path, &format!(".{pid}.body.tmp"));
        self.to_body_model()?.save_npz(&staging)?;
        // The body crate writes the SMPL keys; copy them and append the anny provenance arrays.
        let mut body = NpzReader::open(&staging).map_err(write_error)?;
        let mut writer = NpzWriter::new(
            Cursor::new(Vec::new()),
            Compression::Deflated,
            Origin::file(path),
        );
        for name in body.names().to_vec() {
            let array = body.get(&name).map_err(write_error)?;
            writer.add(&name, &array).map_err(write_error)?;
        }
        let deltas: Vec<f64> = self
            .tpose_deltas
            .iter()
            .flat_map(|m| (0..16).map(move |k| m[(k / 4, k % 4)]))
            .collect();
        let provenance = [
            (
                "anny_phenotype",
                NpyArray::from_f64(&[6], self.phenotype.to_array().to_vec()),
            ),
            (
                "anny_tpose_deltas",
                NpyArray::from_f64(&[self.tpose_deltas.len(), 4, 4], deltas),
            ),
            (
                "anny_bone_labels",
                NpyArray::from_strings(&[self.bone_labels.len()], self.bone_labels.clone()),
            ),
        ];
        for (name, array) in provenance {
            writer
                .add(name, &array.map_err(write_error)?)
                .map_err(write_error)?;
        }
        let keypoints = self
            .keypoints
            .arrays(self.parts.v_template.len())
            .map_err(write_error)?;
        for (name, array) in keypoints {
            writer.add(name, &array).map_err(write_error)?;
        }
        let bytes = writer.finish().map_err(write_error)?.into_inner();
        let io_error = |action, source| OpenBodyError::Io {
            path: path.to_path_buf(),
            action,
            source,
        };
        std::fs::remove_file(&staging).map_err(|e| io_error("remove the staging file", e))?;
        let temporary = with_suffix(path, &format!(".{pid}.tmp"));
        std::fs::write(&temporary, bytes).map_err(|e| io_error("write", e))?;
        std::fs::rename(&temporary, path)
            .map_err(|e| io_error("rename the finished file into place", e))
    }
}

fn with_suffix(path: &Path, suffix: &str) -> std::path::PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(suffix);
    name.into()
}
