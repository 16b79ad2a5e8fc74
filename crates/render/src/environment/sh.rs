//! Irradiance from an environment map as 9 spherical-harmonics coefficients, which the shader
//! evaluates per pixel for the diffuse light on the body.

use super::{EnvironmentMap, column_angle, direction, row_angle};

impl EnvironmentMap {
    /// Irradiance coefficients: radiance projected onto the 9 real spherical harmonics (bands
    /// 0-2), each multiplied by the band's clamped-cosine convolution factor (pi, 2pi/3, pi/4) and
    /// by its basis constant, so that `E(n) = sum_i c_i * p_i(n)` with the plain polynomials
    /// p = [1, y, z, x, xy, yz, 3z^2 - 1, xz, x^2 - y^2] (Ramamoorthi and Hanrahan 2001).
    pub(crate) fn irradiance_sh(&self) -> [[f32; 3]; 9] {
        let mut radiance_sh = [[0.0f64; 3]; 9];
        let (w, h) = (self.width, self.height);
        let columns: Vec<(f32, f32)> = (0..w).map(|col| column_angle(col, w)).collect();
        for row in 0..h {
            let theta0 = std::f64::consts::PI * row as f64 / h as f64;
            let theta1 = std::f64::consts::PI * (row + 1) as f64 / h as f64;
            // Exact solid angle of one texel of this latitude band.
            let solid_angle = (theta0.cos() - theta1.cos()) * std::f64::consts::TAU / w as f64;
            let latitude = row_angle(row, h);
            for (col, &longitude) in columns.iter().enumerate() {
                let d = direction(latitude, longitude).map(f64::from);
                let basis = sh_basis(d);
                let l = self.texels[row * w + col];
                for (coefficient, y) in radiance_sh.iter_mut().zip(basis) {
                    for k in 0..3 {
                        coefficient[k] += l[k] as f64 * y * solid_angle;
                    }
                }
            }
        }
        let pi = std::f64::consts::PI;
        let band_factor = [
            pi,
            2.0 * pi / 3.0,
            2.0 * pi / 3.0,
            2.0 * pi / 3.0,
            pi / 4.0,
            pi / 4.0,
            pi / 4.0,
            pi / 4.0,
            pi / 4.0,
        ];
        let mut out = [[0.0f32; 3]; 9];
        for i in 0..9 {
            for k in 0..3 {
                out[i][k] = (radiance_sh[i][k] * band_factor[i] * SH_CONSTANTS[i]) as f32;
            }
        }
        out
    }
}

/// The shader's reconstruction E(n) = sum c_i p_i(n) of [`EnvironmentMap::irradiance_sh`]'s
/// coefficients at unit normal n, on the CPU (unclamped: the shader clamps it at 0).
pub(crate) fn irradiance(coefficients: &[[f32; 3]; 9], n: [f64; 3]) -> [f64; 3] {
    let basis = sh_basis(n);
    let mut e = [0.0; 3];
    for i in 0..9 {
        for k in 0..3 {
            e[k] += coefficients[i][k] as f64 * basis[i] / SH_CONSTANTS[i];
        }
    }
    e
}

/// Normalisation constants of the real SH basis in the order of [`sh_basis`].
const SH_CONSTANTS: [f64; 9] = [
    0.282_094_791_773_878_1,
    0.488_602_511_902_919_9,
    0.488_602_511_902_919_9,
    0.488_602_511_902_919_9,
    1.092_548_430_592_079_2,
    1.092_548_430_592_079_2,
    0.315_391_565_252_52,
    1.092_548_430_592_079_2,
    0.546_274_215_296_039_6,
];

/// The 9 real SH basis functions at unit direction d, in the shader's polynomial order. The
/// polar axis is z for the band-2 zonal term, which is just a choice of basis: the irradiance
/// reconstruction is rotation invariant.
fn sh_basis(d: [f64; 3]) -> [f64; 9] {
    let [x, y, z] = d;
    let p = [
        1.0,
        y,
        z,
        x,
        x * y,
        y * z,
        3.0 * z * z - 1.0,
        x * z,
        x * x - y * y,
    ];
    let mut out = [0.0; 9];
    for i in 0..9 {
        out[i] = p[i] * SH_CONSTANTS[i];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_sky_gives_pi_times_radiance_everywhere() {
        let sh = EnvironmentMap::from_fn(256, 128, |_| [1.0, 2.0, 0.5]).irradiance_sh();
        for n in [
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.6, -0.8, 0.0],
            [0.0, 0.0, -1.0],
        ] {
            let e = irradiance(&sh, n);
            for (k, l) in [1.0, 2.0, 0.5].iter().enumerate() {
                assert!(
                    (e[k] - std::f64::consts::PI * l).abs() < 1e-3 * l,
                    "{e:?} at {n:?}"
                );
            }
        }
    }

    /// L(w) = 1 + w_y is band-limited to band 1, so its irradiance is exactly
    /// pi + (2 pi / 3) n_y and 9 coefficients reproduce it.
    #[test]
    fn linear_sky_gives_the_closed_form_irradiance() {
        let map = EnvironmentMap::from_fn(512, 256, |d| [1.0 + d[1]; 3]);
        let sh = map.irradiance_sh();
        for n in [
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.8, 0.6, 0.0],
            [0.0, 0.0, 1.0],
        ] {
            let expected = std::f64::consts::PI + 2.0 * std::f64::consts::PI / 3.0 * n[1];
            let e = irradiance(&sh, n)[0];
            assert!(
                (e - expected).abs() < 2e-3,
                "E({n:?}) = {e}, expected {expected}"
            );
        }
    }
}
