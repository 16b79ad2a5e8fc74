//! Check 5b, protocols: each `protocols/{split}_p{k}.txt` lists exactly the samples with
//! tau >= threshold_k (sorted), and `protocols.json` has the right counts and means.

use std::collections::BTreeSet;
use std::path::Path;

use serde_json::Value;

use crate::dataset::{Record, SplitRecords};
use crate::json::Field;
use crate::report::{CheckResult, Probe};

/// One figure of a sample, averaged over a protocol's members.
type RecordFigure = fn(&Record) -> f64;

const MEAN_REL_TOL: f64 = 1e-9;

/// The members of a protocol: the samples with tau >= threshold, sorted by id (the order of the
/// member list and of the protocol's HumanData rows).
pub fn protocol_members(records: &[Record], threshold: f64) -> Vec<&Record> {
    let mut members: Vec<&Record> = records
        .iter()
        .filter(|r| r.protocol_tau() >= threshold)
        .collect();
    members.sort_by(|a, b| a.id.cmp(&b.id));
    members
}

pub fn check_protocols(result: &mut CheckResult, root: &Path, splits: &[SplitRecords]) {
    let json_path = root.join("protocols").join("protocols.json");
    let mut json_probe = Probe::new("protocols/protocols.json");
    let json: Option<Value> = match std::fs::read_to_string(&json_path) {
        Err(e) => {
            json_probe.require("protocols.json", None, false, || {
                (format!("unreadable: {e}"), "present".into())
            });
            None
        }
        Ok(text) => match serde_json::from_str(&text) {
            Ok(v) => Some(v),
            Err(e) => {
                json_probe.require("protocols.json", None, false, || {
                    (format!("not JSON: {e}"), "JSON".into())
                });
                None
            }
        },
    };
    for split in splits {
        let name = &split.info.name;
        for (i, &threshold) in split.info.protocols.iter().enumerate() {
            let k = i + 1;
            let file = format!("protocols/{name}_p{k}.txt");
            let mut p = Probe::new(file.clone());
            check_member_file(
                &mut p,
                &root.join(&file),
                &file,
                name,
                &split.records,
                threshold,
            );
            result.add(p);
        }
        let extra = format!("protocols/{name}_p{}.txt", split.info.protocols.len() + 1);
        if root.join(&extra).exists() {
            let mut p = Probe::new(extra.clone());
            p.require(
                "protocol file beyond the recipe's thresholds",
                None,
                false,
                || (extra.clone(), "absent".into()),
            );
            result.add(p);
        }
        if let Some(json) = &json {
            check_split_json(&mut json_probe, &Field::root(json).get(name), split);
        }
    }
    result.add(json_probe);
}

fn check_member_file(
    p: &mut Probe,
    path: &Path,
    file: &str,
    split: &str,
    records: &[Record],
    threshold: f64,
) {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) => {
            return p.require("protocol member list", None, false, || {
                (format!("unreadable: {e}"), "present".into())
            });
        }
    };
    let listed: Vec<&str> = text.lines().collect();
    p.require(
        "ids sorted, one per line, no duplicates",
        None,
        listed.windows(2).all(|w| w[0] < w[1]),
        || {
            (
                "unsorted or duplicated".into(),
                "strictly increasing ids".into(),
            )
        },
    );
    let listed: BTreeSet<&str> = listed.into_iter().collect();
    let expected = protocol_members(records, threshold);
    let wanted: BTreeSet<&str> = expected.iter().map(|r| r.id.as_str()).collect();
    for r in &expected {
        if !listed.contains(r.id.as_str()) {
            p.fail_for(
                format!("{split}/{}", r.id),
                &format!("{file} membership"),
                "absent".into(),
                format!("listed (tau {} >= {threshold})", r.protocol_tau()),
            );
        }
    }
    for id in listed.difference(&wanted) {
        let why = records
            .iter()
            .find(|r| r.id == *id)
            .map_or("no such sample".to_string(), |r| {
                format!("tau {} < {threshold}", r.protocol_tau())
            });
        p.fail_for(
            format!("{split}/{id}"),
            &format!("{file} membership"),
            "listed".into(),
            format!("absent ({why})"),
        );
    }
    p.equal("member count", None, listed.len(), wanted.len());
}

fn check_split_json(p: &mut Probe, entry: &Field, split: &SplitRecords) {
    let records = &split.records;
    let name = &split.info.name;
    let read = |f: Field, what: &str, p: &mut Probe| -> Option<f64> {
        match f.f64() {
            Ok(v) => Some(v),
            Err(e) => {
                p.require(what, None, false, || (e.found.clone(), e.expected.clone()));
                None
            }
        }
    };
    if let Some(samples) = read(entry.get("samples"), &format!("{name}.samples"), p) {
        p.equal(
            &format!("{name}.samples"),
            None,
            samples,
            records.len() as f64,
        );
    }
    match entry.get("thresholds").vec_f64() {
        Ok(t) => {
            p.equal(
                &format!("{name}.thresholds"),
                None,
                t,
                split.info.protocols.clone(),
            );
        }
        Err(e) => p.require(&e.path, None, false, || {
            (e.found.clone(), e.expected.clone())
        }),
    }
    let protocols = match entry
        .get("protocols")
        .items_exact(split.info.protocols.len())
    {
        Ok(items) => items,
        Err(e) => {
            return p.require(&format!("{name}.{}", e.path), None, false, || {
                (e.found.clone(), e.expected.clone())
            });
        }
    };
    for (i, (item, &threshold)) in protocols.iter().zip(&split.info.protocols).enumerate() {
        let members = protocol_members(records, threshold);
        let n = members.len();
        let mean = |f: fn(&Record) -> f64| {
            if n == 0 {
                0.0
            } else {
                members.iter().map(|r| f(r)).sum::<f64>() / n as f64
            }
        };
        let label = |key: &str| format!("{name}.protocols[{i}].{key}");
        for (key, expected) in [
            ("k", (i + 1) as f64),
            ("threshold", threshold),
            ("count", n as f64),
        ] {
            if let Some(v) = read(item.get(key), &label(key), p) {
                p.equal(&label(key), None, v, expected);
            }
        }
        let means: [(&str, RecordFigure); 4] = [
            ("mean_focal_px", |r| r.camera.focal_px),
            ("mean_fov_deg", |r| r.camera.fov_deg),
            ("mean_t_z", |r| r.t_z),
            ("mean_tau", Record::protocol_tau),
        ];
        for (key, f) in means {
            if let Some(v) = read(item.get(key), &label(key), p) {
                let expected = mean(f);
                if expected == 0.0 {
                    p.close(&label(key), None, v, 0.0, 0.0)
                } else {
                    p.rel(&label(key), None, v, expected, MEAN_REL_TOL)
                };
            }
        }
    }
}
