//! Check 8, Zolly parity: the 56x56 training targets Zolly's `render_gt_iuvd_real` renders online
//! (IUV mask and distortion = transl_z / z in the crop of the squared box), derived by ray casting
//! the crop's pixel centres, against our full-resolution images resampled into that crop.
//!
//! Resampling takes the full-image pixel that contains each crop sample point (nearest pixel).
//! The two can differ only by what changes inside that pixel, so the tolerance is:
//! - mask: equal, unless the 3x3 pixels around the nearest one hold both body and background
//!   (the silhouette passes within about a pixel), except on at most [`MAX_OUTLIER_FRACTION`]
//!   of the crop (gaps and features thinner than a pixel);
//! - distortion: where all 3x3 pixels are body, Zolly's `transl_z / z` at the crop sample lies
//!   within the range of our 3x3 values converted to `transl_z` (the sample lies inside the hull
//!   of their centres), widened by [`RANGE_SLACK`] for curvature, except on at most
//!   [`MAX_OUTLIER_FRACTION`] of the interior (sub-pixel features). A crop sample that sees,
//!   through a gap thinner than a pixel, a surface that lies behind the nearest surface at one
//!   of the nine pixel centres (within the slack) is not an outlier: both images are right.
//!
//! Crop samples whose neighbourhood leaves the image are not comparable (Zolly renders the mesh
//! past the image border; our images stop there) and are skipped.

use super::pixels::{Labels, MAX_LAYERS};
use crate::geometry::zolly_crop_intrinsics;
use crate::raycast::{Intrinsics, RayCaster};
use crate::report::Probe;

/// `uv_res` of Zolly's renderers.
pub const ZOLLY_RES: u32 = 56;
/// Relative widening of our 3x3 range, for surface curvature between pixel centres.
pub const RANGE_SLACK: f64 = 1e-3;
/// Features thinner than a full-image pixel (fingers, ears, the nose) can be seen by a crop sample
/// and missed by all nine pixel centres around it; up to this fraction of the interior may do so.
pub const MAX_OUTLIER_FRACTION: f64 = 0.01;

/// Sums over one sample's compared crop pixels; added in sample order for the report.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ZollyStats {
    /// Interior crop pixels where both distortions were compared.
    pub compared: usize,
    pub sum_abs_distortion_diff: f64,
    pub max_abs_distortion_diff: f64,
    /// Crop pixels outside the silhouette band where the masks disagree.
    pub mask_disagreements: usize,
}

pub fn check_zolly(
    p: &mut Probe,
    labels: &Labels,
    caster: &RayCaster,
    k: &Intrinsics,
    bbox: [f64; 4],
    t_z: f64,
    transl_z: f64,
) -> ZollyStats {
    let [x, y, w, h] = bbox;
    let centre = [x + w / 2.0, y + h / 2.0];
    let scale = w.max(h);
    let crop_k = zolly_crop_intrinsics(k, centre, scale, ZOLLY_RES);
    let (width, height) = (labels.size[0] as i64, labels.size[1] as i64);
    let mut stats = ZollyStats::default();
    let mut outliers = 0usize;
    let mut mask_compared = 0usize;
    let mut first_disagreement: Option<[u32; 2]> = None;
    let mut worst: (f64, Option<[u32; 2]>, f64, [f64; 2]) = (0.0, None, 0.0, [0.0; 2]);
    for row in 0..ZOLLY_RES {
        for col in 0..ZOLLY_RES {
            let hit = caster.cast_pixel(&crop_k, col, row);
            // The crop sample's position in the full image: same ray, full-image intrinsics.
            let dir = crop_k.ray_direction(f64::from(col) + 0.5, f64::from(row) + 0.5);
            let (u, v) = (k.fx * dir[0] + k.cx, k.fy * dir[1] + k.cy);
            let (pu, pv) = (u.floor() as i64, v.floor() as i64);
            if pu < 1 || pv < 1 || pu + 1 >= width || pv + 1 >= height {
                continue;
            }
            let index = |du: i64, dv: i64| ((pv + dv) * width + pu + du) as usize;
            let block: Vec<usize> = (-1..=1)
                .flat_map(|dv| (-1..=1).map(move |du| (du, dv)))
                .map(|(du, dv)| index(du, dv))
                .collect();
            let body = block.iter().filter(|&&i| labels.is_body(i)).count();
            let pixel = Some([pu as u32, pv as u32]);
            let ours = labels.is_body(index(0, 0));
            if body == 0 || body == block.len() {
                mask_compared += 1;
                if hit.is_some() != ours {
                    stats.mask_disagreements += 1;
                    first_disagreement = first_disagreement.or(pixel);
                }
            }
            let (Some(hit), true) = (hit, body == block.len()) else {
                continue;
            };
            // Ours, converted to Zolly's numerator: d * transl_z / T_z = transl_z / z.
            let ours = block
                .iter()
                .map(|&i| f64::from(labels.distortion[i]) * transl_z / t_z);
            let lo = ours.clone().fold(f64::INFINITY, f64::min);
            let hi = ours.fold(f64::NEG_INFINITY, f64::max);
            let zolly = transl_z / hit.z;
            let outside = (zolly - zolly.clamp(lo, hi)).abs() / (RANGE_SLACK * zolly);
            let behind_ours = || {
                block.iter().any(|&i| {
                    let (col, row) = (i as i64 % width, i as i64 / width);
                    caster
                        .hits_beyond(k.ray_direction(col as f64 + 0.5, row as f64 + 0.5), 0.0)
                        // Behind the nearest surface: that one is what our pixel shows.
                        .skip(1)
                        .take(MAX_LAYERS)
                        .any(|h| (transl_z / h.z - zolly).abs() <= RANGE_SLACK * zolly)
                })
            };
            if outside > 1.0 && !behind_ours() {
                outliers += 1;
                if outside > worst.0 {
                    worst = (outside, pixel, zolly, [lo, hi]);
                }
            }
            let zolly_distortion = zolly;
            let ours_distortion = f64::from(labels.distortion[index(0, 0)]) * transl_z / t_z;
            let diff = (zolly_distortion - ours_distortion).abs();
            stats.compared += 1;
            stats.sum_abs_distortion_diff += diff;
            stats.max_abs_distortion_diff = stats.max_abs_distortion_diff.max(diff);
        }
    }
    let fraction = if stats.compared == 0 {
        0.0
    } else {
        outliers as f64 / stats.compared as f64
    };
    let (_, at, value, [lo, hi]) = worst;
    let what = match at {
        Some([u, v]) => format!(
            "fraction of interior crop pixels outside our 3x3 range (worst: pixel ({u}, {v}) d_zolly {value} vs [{lo}, {hi}])"
        ),
        None => "fraction of interior crop pixels outside our 3x3 range".to_string(),
    };
    p.close(&what, None, fraction, 0.0, MAX_OUTLIER_FRACTION);
    let mask_fraction = if mask_compared == 0 {
        0.0
    } else {
        stats.mask_disagreements as f64 / mask_compared as f64
    };
    let what = match first_disagreement {
        Some([u, v]) => format!(
            "fraction of crop pixels away from the silhouette where the masks disagree (first: pixel ({u}, {v}))"
        ),
        None => {
            "fraction of crop pixels away from the silhouette where the masks disagree".to_string()
        }
    };
    p.close(&what, None, mask_fraction, 0.0, MAX_OUTLIER_FRACTION);
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plane at z = 2 filling the middle of a 64x64 image: Zolly's crop of its box sees the
    /// same plane, so the distortions agree exactly (up to the T_z / transl_z conversion).
    #[test]
    fn a_plane_agrees_and_a_shifted_mask_does_not() {
        let verts = [
            [-0.5, -0.5, 2.0],
            [0.5, -0.5, 2.0],
            [0.5, 0.5, 2.0],
            [-0.5, 0.5, 2.0],
        ];
        let caster = RayCaster::new(&verts, &[[0, 1, 2], [0, 2, 3]]).unwrap();
        let k = Intrinsics {
            fx: 64.0,
            fy: 64.0,
            cx: 32.0,
            cy: 32.0,
        };
        // The plane covers pixels 16..48.
        let (t_z, transl_z) = (2.0, 1.8);
        let mut labels = Labels::background(64, 64);
        for y in 16..48 {
            for x in 16..48 {
                let i = y * 64 + x;
                labels.iuv[3 * i] = 1;
                labels.depth[i] = 2.0;
                labels.distortion[i] = 1.0;
            }
        }
        // A box larger than the body, so the crop also samples background.
        let bbox = [8.0, 8.0, 48.0, 40.0];
        let mut p = Probe::new("s");
        let stats = check_zolly(&mut p, &labels, &caster, &k, bbox, t_z, transl_z);
        assert!(!p.failed());
        assert!(stats.compared > 1000, "{stats:?}");
        assert!(stats.max_abs_distortion_diff < 1e-12, "{stats:?}");
        assert_eq!(stats.mask_disagreements, 0);

        // Shift our mask three pixels right: Zolly's mask disagrees away from the silhouette.
        let mut shifted = labels.clone();
        for y in 16..48 {
            for x in [16, 17, 18] {
                let i = y * 64 + x;
                shifted.iuv[3 * i] = 0;
                shifted.depth[i] = 0.0;
                shifted.distortion[i] = 0.0;
            }
        }
        let mut p = Probe::new("s");
        let stats = check_zolly(&mut p, &shifted, &caster, &k, bbox, t_z, transl_z);
        assert!(p.failed());
        assert!(stats.mask_disagreements > 0);
    }

    /// A plane at z = 2 with a slit between image columns 31.6 and 31.9 (between two pixel
    /// centres), in front of a plane at z = 3: one column of crop samples sees the back plane
    /// through the slit while every full-image pixel centre sees the front.
    #[test]
    fn a_crop_sample_through_a_slit_is_no_outlier_a_wrong_distortion_is() {
        let k = Intrinsics {
            fx: 64.0,
            fy: 64.0,
            cx: 32.0,
            cy: 32.0,
        };
        let at = |u: f64, v: f64, z: f64| {
            [(u - 32.0) * z / 64.0, (v - 32.0) * z / 64.0, z].map(|c| c as f32)
        };
        let mut verts = Vec::new();
        let mut faces = Vec::new();
        for (u0, u1, z) in [(16.0, 31.6, 2.0), (31.9, 48.0, 2.0), (16.0, 48.0, 3.0)] {
            let first = verts.len() as u32;
            verts.extend([
                at(u0, 16.0, z),
                at(u1, 16.0, z),
                at(u1, 48.0, z),
                at(u0, 48.0, z),
            ]);
            faces.extend([[first, first + 1, first + 2], [first, first + 2, first + 3]]);
        }
        let caster = RayCaster::new(&verts, &faces).unwrap();
        let (t_z, transl_z) = (2.0, 1.8);
        let n = 64 * 64;
        let mut labels = Labels::background(64, 64);
        for i in 0..n {
            if let Some(hit) = caster.cast_pixel(&k, (i % 64) as u32, (i / 64) as u32) {
                labels.iuv[3 * i] = 1;
                labels.depth[i] = hit.z as f32;
                labels.distortion[i] = (t_z / hit.z) as f32;
            }
        }
        assert!(labels.depth.iter().all(|&z| z == 0.0 || z == 2.0));
        let bbox = [16.0, 16.0, 32.0, 32.0];
        let mut p = Probe::new("s");
        check_zolly(&mut p, &labels, &caster, &k, bbox, t_z, transl_z);
        assert!(
            !p.failed(),
            "the slit's crop samples see a surface behind ours"
        );

        let mut scaled = labels.clone();
        for d in &mut scaled.distortion {
            *d *= 1.01;
        }
        let mut p = Probe::new("s");
        check_zolly(&mut p, &scaled, &caster, &k, bbox, t_z, transl_z);
        assert!(p.failed(), "a distortion 1 % off everywhere");
    }
}
