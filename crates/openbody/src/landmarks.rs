//! The open body's keypoints beyond the 24 joints, picked by anatomy on the T-posed template (SMPL's
//! frame: +Y up, +Z forward, +X the body's left): the 21 landmark vertices of SMPL's 45 joints and
//! the regressors of SPIN's 9 extra joints and of the 17 H36M joints, as combinations of the joint
//! regressor's rows and of landmark vertices, so they follow every shape. docs/OPEN_BODY.md gives
//! the rules and the checks.

use std::collections::BTreeMap;

use pdhuman_body::{
    BodyKeypoints, NUM_BODY_JOINTS, NUM_EXTRA_JOINTS, NUM_H36M_JOINTS, NUM_LANDMARKS, Regressor,
};

use crate::anny::AnnyModel;
use crate::build::ORIGIN;
use crate::error::OpenBodyError;

/// The half-width (metres) of the midline band the chin is looked for in.
const MIDLINE_HALF_WIDTH_M: f64 = 0.01;

/// What the picking rules read: the template, the skin mask, the merged SMPL weights, Anny's own
/// per-bone weights, the template joints and the joint regressor.
pub struct TemplateAnatomy<'a> {
    pub vertices: &'a [[f64; 3]],
    pub skin: &'a [bool],
    pub weights: &'a [[f64; NUM_BODY_JOINTS]],
    pub model: &'a AnnyModel,
    pub joints: &'a [[f64; 3]; NUM_BODY_JOINTS],
    pub j_regressor: &'a [Vec<(u32, f64)>],
}

/// SMPL joints the rules name.
const HEAD: usize = 15;
const NECK: usize = 12;
const ANKLES: [usize; 2] = [7, 8];
const FEET: [usize; 2] = [10, 11];
const WRISTS: [usize; 2] = [20, 21];

impl TemplateAnatomy<'_> {
    /// The SMPL joint with the largest merged weight at `vertex`.
    fn segment(&self, vertex: usize) -> usize {
        let w = &self.weights[vertex];
        (0..NUM_BODY_JOINTS).fold(0, |best, j| if w[j] > w[best] { j } else { best })
    }

    /// The Anny bone with the largest weight at `vertex`.
    fn anny_bone(&self, vertex: usize) -> Option<usize> {
        self.model.rig.weights[vertex]
            .iter()
            .fold(None, |best: Option<(u8, f64)>, &(b, w)| match best {
                Some((_, bw)) if bw >= w => best,
                _ => Some((b, w)),
            })
            .map(|(b, _)| usize::from(b))
    }

    /// The vertex maximising `score` among those passing `keep`; an error names `what` if none does.
    fn pick(
        &self,
        what: &str,
        keep: impl Fn(usize) -> bool,
        score: impl Fn(&[f64; 3]) -> f64,
    ) -> Result<u32, OpenBodyError> {
        (0..self.vertices.len())
            .filter(|&v| keep(v))
            .map(|v| (v, score(&self.vertices[v])))
            .fold(None, |best: Option<(usize, f64)>, (v, s)| match best {
                Some((_, bs)) if bs >= s => best,
                _ => Some((v, s)),
            })
            .map(|(v, _)| v as u32)
            .ok_or_else(|| OpenBodyError::Numerical {
                what: format!("landmark {what}"),
                detail: "no template vertex satisfies its rule".into(),
            })
    }

    fn skin_of(&self, segments: &[usize], v: usize) -> bool {
        self.skin[v] && segments.contains(&self.segment(v))
    }

    /// The 21 landmarks in `LANDMARK_NAMES` order.
    fn landmarks(&self) -> Result<[u32; NUM_LANDMARKS], OpenBodyError> {
        let head = |v| self.skin_of(&[HEAD], v);
        let eye = |side: &str| -> Result<u32, OpenBodyError> {
            let bone = self.model.bone(&format!("eye.{side}"))?;
            self.pick(
                &format!("eye.{side}"),
                |v| !self.skin[v] && self.anny_bone(v) == Some(bone),
                |p| p[2],
            )
        };
        // side 0 = left (+X), 1 = right.
        let sign = |side: usize| if side == 0 { 1.0 } else { -1.0 };
        let foot = |side: usize| {
            let toes: Vec<usize> = (0..self.vertices.len())
                .filter(|&v| self.skin_of(&[FEET[side]], v))
                .collect();
            let mut lateral: Vec<f64> = toes
                .iter()
                .map(|&v| sign(side) * self.vertices[v][0])
                .collect();
            lateral.sort_by(f64::total_cmp);
            let quantile = |q: f64| lateral[((lateral.len() - 1) as f64 * q) as usize];
            (toes, quantile(0.5), quantile(0.75))
        };
        let mut ids = Vec::with_capacity(NUM_LANDMARKS);
        ids.push(self.pick("nose", head, |p| p[2])?);
        ids.push(eye("R")?);
        ids.push(eye("L")?);
        ids.push(self.pick("right_ear", head, |p| -p[0])?);
        ids.push(self.pick("left_ear", head, |p| p[0])?);
        for side in [0, 1] {
            let (toes, median, upper_quartile) = foot(side);
            let lateral = |v: usize| sign(side) * self.vertices[v][0];
            ids.push(self.pick(
                "big toe",
                |v| toes.contains(&v) && lateral(v) <= median,
                |p| p[2],
            )?);
            ids.push(self.pick(
                "small toe",
                |v| toes.contains(&v) && lateral(v) >= upper_quartile,
                |p| p[2],
            )?);
            let ankle = self.joints[ANKLES[side]];
            ids.push(self.pick(
                "heel",
                |v| self.skin_of(&[ANKLES[side]], v) && self.vertices[v][1] < ankle[1],
                |p| -p[2],
            )?);
        }
        for (side, suffix) in [(0, "L"), (1, "R")] {
            let wrist = self.joints[WRISTS[side]];
            for finger in 1..=5 {
                let label = format!("finger{finger}-3.{suffix}");
                let bone = self.model.bone(&label)?;
                ids.push(self.pick(
                    &label,
                    |v| self.skin[v] && self.anny_bone(v) == Some(bone),
                    |p| distance(p, &wrist),
                )?);
            }
        }
        ids.try_into()
            .map_err(|ids: Vec<u32>| OpenBodyError::Numerical {
                what: "landmarks".into(),
                detail: format!("picked {}, expected {NUM_LANDMARKS}", ids.len()),
            })
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

/// A regressor row as a weighted sum of rows.
fn combine(terms: &[(&[(u32, f64)], f64)]) -> Vec<(u32, f64)> {
    let mut sum: BTreeMap<u32, f64> = BTreeMap::new();
    for (row, coefficient) in terms {
        for &(vertex, weight) in *row {
            *sum.entry(vertex).or_insert(0.0) += coefficient * weight;
        }
    }
    sum.into_iter().collect()
}

/// The landmarks and both regressors of the open body.
pub fn open_body_keypoints(anatomy: &TemplateAnatomy) -> Result<BodyKeypoints, OpenBodyError> {
    let landmarks = anatomy.landmarks()?;
    let j = |joint: usize| anatomy.j_regressor[joint].as_slice();
    let headtop_row = [(
        anatomy.pick("headtop", |v| anatomy.skin_of(&[HEAD], v), |p| p[1])?,
        1.0,
    )];
    let front_of_head = anatomy.joints[HEAD][2];
    let jaw_row = [(
        anatomy.pick(
            "jaw",
            |v| {
                let p = anatomy.vertices[v];
                anatomy.skin_of(&[HEAD], v)
                    && p[0].abs() < MIDLINE_HALF_WIDTH_M
                    && p[2] > front_of_head
            },
            |p| -p[1],
        )?,
        1.0,
    )];
    let headtop: &[(u32, f64)] = &headtop_row;
    let pelvis = combine(&[(j(1), 0.5), (j(2), 0.5)]);
    let thorax = combine(&[(j(16), 0.5), (j(17), 0.5)]);
    let spine = combine(&[(&pelvis, 0.5), (&thorax, 0.5)]);
    let neck = combine(&[(j(NECK), 0.5), (j(HEAD), 0.5)]);
    let head = combine(&[(j(HEAD), 0.5), (headtop, 0.5)]);
    let extra = vec![
        j(2).to_vec(),
        j(1).to_vec(),
        neck.clone(),
        headtop.to_vec(),
        pelvis.clone(),
        thorax,
        spine.clone(),
        jaw_row.to_vec(),
        head.clone(),
    ];
    let h36m = vec![
        pelvis,
        j(1).to_vec(),
        j(4).to_vec(),
        j(7).to_vec(),
        j(2).to_vec(),
        j(5).to_vec(),
        j(8).to_vec(),
        spine,
        neck,
        head,
        headtop.to_vec(),
        j(16).to_vec(),
        j(18).to_vec(),
        j(20).to_vec(),
        j(17).to_vec(),
        j(19).to_vec(),
        j(21).to_vec(),
    ];
    let vertex_count = anatomy.vertices.len();
    Ok(BodyKeypoints {
        regressor_files: Vec::new(),
        landmarks: Some(landmarks),
        extra: Some(Regressor::new(
            ORIGIN,
            "J_regressor_extra",
            extra,
            NUM_EXTRA_JOINTS,
            vertex_count,
        )?),
        h36m: Some(Regressor::new(
            ORIGIN,
            "J_regressor_h36m",
            h36m,
            NUM_H36M_JOINTS,
            vertex_count,
        )?),
    })
}
