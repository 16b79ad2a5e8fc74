//! Anny's phenotype calibration (`shape_calibration/{boys,girls}.pth`): the map from years to anny age
//! and Beta distributions of height, weight, muscle and proportions conditional on age, as in
//! `anny.shape_distribution.SimpleShapeDistribution`.

use pdhuman_pyio::{Origin, PyValue, load_torch_from_bytes};
use rand::Rng;
use rand_distr::{Beta, Distribution};

use crate::error::OpenBodyError;
use crate::phenotype::{Phenotype, hat_weights};
use crate::wheel::Wheel;

/// Piecewise-linear anchors of one Beta parameter pair over anny age.
#[derive(Clone, Debug, PartialEq)]
struct ConditionalBeta {
    age_anchors: Vec<f64>,
    alpha: Vec<f64>,
    beta: Vec<f64>,
}

impl ConditionalBeta {
    /// `Beta(alpha(age), beta(age))`, the parameters interpolated without extrapolation (clamped).
    fn at(&self, age: f64) -> (f64, f64) {
        let w = hat_weights(age, &self.age_anchors);
        let dot = |values: &[f64]| w.iter().zip(values).map(|(w, v)| w * v).sum::<f64>();
        (dot(&self.alpha), dot(&self.beta))
    }
}

/// One sex's tables: height, weight, muscle, proportions.
#[derive(Clone, Debug, PartialEq)]
struct Tables([ConditionalBeta; 4]);

/// The calibration of both sexes and the years -> anny age map.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    years_anchors: Vec<f64>,
    anny_age_anchors: Vec<f64>,
    boys: Tables,
    girls: Tables,
}

const DISTRIBUTIONS: [&str; 4] = [
    "conditional_height_distribution",
    "conditional_weight_distribution",
    "conditional_muscle_distribution",
    "conditional_proportions_distribution",
];

impl Calibration {
    pub fn load(wheel: &Wheel) -> Result<Self, OpenBodyError> {
        let (boys_mapping, boys) = load_tables(wheel, "shape_calibration/boys.pth")?;
        let (girls_mapping, girls) = load_tables(wheel, "shape_calibration/girls.pth")?;
        if boys_mapping != girls_mapping {
            return Err(wheel.content_error(
                "shape_calibration/girls.pth",
                "morphological_age_mapping",
                "the same age mapping as boys.pth",
                "a different one",
            ));
        }
        let (years_anchors, anny_age_anchors) = boys_mapping;
        Ok(Self {
            years_anchors,
            anny_age_anchors,
            boys,
            girls,
        })
    }

    /// Anny age of a body `years` old (piecewise linear between the calibration's anchors).
    pub fn anny_age(&self, years: f64) -> f64 {
        let w = hat_weights(years, &self.years_anchors);
        w.iter()
            .zip(&self.anny_age_anchors)
            .map(|(w, a)| w * a)
            .sum()
    }

    /// Draws one phenotype as Anny's sampler does, with the age uniform in `years` and gender U(0, 1):
    /// gender <= 0.5 uses the boys' tables. Draw order: years, gender, height, weight, muscle, proportions.
    pub fn sample(
        &self,
        rng: &mut impl Rng,
        years: (f64, f64),
    ) -> Result<Phenotype, OpenBodyError> {
        let age = self.anny_age(rng.random_range(years.0..=years.1));
        let gender: f64 = rng.random();
        let tables = if gender <= 0.5 {
            &self.boys
        } else {
            &self.girls
        };
        let mut values = [0.0; 4];
        for (value, (table, name)) in values.iter_mut().zip(tables.0.iter().zip(DISTRIBUTIONS)) {
            let (alpha, beta) = table.at(age);
            let distribution = Beta::new(alpha, beta).map_err(|e| OpenBodyError::Numerical {
                what: format!("{name} at anny age {age}"),
                detail: format!("Beta({alpha}, {beta}): {e}"),
            })?;
            *value = distribution.sample(rng);
        }
        let [height, weight, muscle, proportions] = values;
        Ok(Phenotype {
            gender,
            age,
            muscle,
            weight,
            height,
            proportions,
        })
    }
}

type AgeMapping = (Vec<f64>, Vec<f64>);

fn load_tables(wheel: &Wheel, name: &str) -> Result<(AgeMapping, Tables), OpenBodyError> {
    let member = format!("anny/data/{name}");
    let origin = Origin::member(wheel.path(), member.clone());
    let torch_error = |source: pdhuman_pyio::PyIoError| OpenBodyError::Torch {
        path: wheel.path().to_path_buf(),
        member: member.clone(),
        source: Box::new(source.at(&origin)),
    };
    let root = load_torch_from_bytes(&wheel.read_data(name)?, &origin).map_err(torch_error)?;
    let vector = |dict: &PyValue, key: &str| -> Result<Vec<f64>, OpenBodyError> {
        let value = dict.require(key).map_err(torch_error)?;
        let array = value
            .as_array()
            .ok_or_else(|| wheel.content_error(name, key, "a 1-d tensor", value.describe()))?;
        if array.shape().len() != 1 || array.is_empty() {
            return Err(wheel.content_error(
                name,
                key,
                "a non-empty 1-d tensor",
                format!("shape {:?}", array.shape()),
            ));
        }
        array.to_f64().map_err(torch_error)
    };
    let section = |key: &str| root.require(key).map_err(torch_error);
    let mapping = section("morphological_age_mapping")?;
    let years = vector(mapping, "morphological_age_anchors")?;
    let ages = vector(mapping, "anny_age_anchors")?;
    check_pairs(wheel, name, "morphological_age_mapping", &years, &ages)?;
    let mut tables = Vec::with_capacity(4);
    for key in DISTRIBUTIONS {
        let dict = section(key)?;
        let table = ConditionalBeta {
            age_anchors: vector(dict, "age_anchors")?,
            alpha: vector(dict, "alpha_anchors")?,
            beta: vector(dict, "beta_anchors")?,
        };
        check_pairs(wheel, name, key, &table.age_anchors, &table.alpha)?;
        check_pairs(wheel, name, key, &table.age_anchors, &table.beta)?;
        tables.push(table);
    }
    let tables: [ConditionalBeta; 4] = tables
        .try_into()
        .map_err(|_| wheel.content_error(name, "tables", "4", "other"))?;
    Ok(((years, ages), Tables(tables)))
}

/// Anchors must increase strictly and pair up one to one with their values.
fn check_pairs(
    wheel: &Wheel,
    name: &str,
    key: &str,
    anchors: &[f64],
    values: &[f64],
) -> Result<(), OpenBodyError> {
    if anchors.len() != values.len()
        || anchors
            .windows(2)
            .any(|w| w[0] >= w[1] || w[0].is_nan() || w[1].is_nan())
    {
        return Err(wheel.content_error(
            name,
            key,
            "strictly increasing anchors with one value each",
            format!(
                "{} anchors {anchors:?}, {} values",
                anchors.len(),
                values.len()
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditional_beta_interpolates_linearly_and_clamps() {
        let table = ConditionalBeta {
            age_anchors: vec![0.0, 1.0],
            alpha: vec![1.0, 3.0],
            beta: vec![2.0, 2.0],
        };
        assert_eq!(table.at(0.5), (2.0, 2.0));
        assert_eq!(table.at(7.0), (3.0, 2.0));
    }
}
