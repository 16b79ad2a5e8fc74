//! `pdhuman stats --against paper`: exit code 0 on a dataset whose records reproduce the paper's
//! table, 1 on one that does not, with each cell's deviation printed; and the records-only
//! statistics of the default camera distribution against its density's moments.

use std::path::Path;

use serde_json::Value;

use crate::util::*;

/// The paper's table: (label, samples, tau >=, f at 512 px, FoV, T_z), p1 ... p5.
const PAPER_TEST: [(usize, f64, f64, f64, f64); 5] = [
    (27_448, 1.4, 230.0, 102.0, 1.1),
    (12_225, 1.8, 191.0, 110.0, 0.9),
    (6_601, 2.2, 180.0, 112.0, 0.8),
    (4_166, 2.6, 176.0, 112.0, 0.8),
    (2_821, 3.0, 174.0, 113.7, 0.8),
];

/// `template` with the camera's FoV and focal length, T_z and tau replaced.
fn record(template: &Value, width: f64, [f, fov, t_z, tau]: [f64; 4]) -> String {
    let mut r = template.clone();
    r["camera"]["focal_px"] = (f * width / 512.0).into();
    r["camera"]["fov_deg"] = fov.into();
    r["T_z"] = t_z.into();
    r["tau"] = tau.into();
    r["tau_vertices"] = tau.into();
    r.to_string()
}

/// Rewrites the ci-tiny dataset at `dir` so that its records reproduce the paper's table: 1,000
/// test records in nested tau bands with the paper's shares, each band's values chosen so that
/// every protocol's means are the paper's, and 10 train records at the train means.
fn write_paper_records(dir: &Path) {
    let width = 128.0;
    let template = records(dir, "test").remove(0);
    // Records per band (tau in [threshold k, threshold k+1)): the paper's counts scaled to 1,000.
    let cumulative: Vec<usize> = PAPER_TEST
        .iter()
        .map(|p| (p.0 as f64 * 1000.0 / 27_448.0).round() as usize)
        .collect();
    let mut lines = Vec::new();
    for k in (0..5).rev() {
        let n_here = cumulative[k] - cumulative.get(k + 1).copied().unwrap_or(0);
        let (_, tau, f, fov, t_z) = PAPER_TEST[k];
        // The band's value v makes the mean over this band and the stricter ones the paper's:
        // (v n_here + mean_{k+1} n_{k+1}) / n_k = mean_k.
        let band = |mean_k: f64, mean_next: Option<f64>| match (k + 1 < 5, mean_next) {
            (true, Some(next)) => {
                (mean_k * cumulative[k] as f64 - next * cumulative[k + 1] as f64) / n_here as f64
            }
            _ => mean_k,
        };
        let next = PAPER_TEST.get(k + 1);
        let values = [
            band(f, next.map(|p| p.2)),
            band(fov, next.map(|p| p.3)),
            band(t_z, next.map(|p| p.4)),
            tau + 0.1,
        ];
        lines.extend((0..n_here).map(|_| record(&template, width, values)));
    }
    std::fs::write(dir.join("samples/test.jsonl"), lines.join("\n") + "\n").unwrap();
    let train = records(dir, "train").remove(0);
    let train_lines: Vec<String> = (0..10)
        .map(|_| record(&train, width, [245.0, 98.6, 1.3, 1.2]))
        .collect();
    std::fs::write(
        dir.join("samples/train.jsonl"),
        train_lines.join("\n") + "\n",
    )
    .unwrap();
}

#[test]
fn stats_against_paper_passes_the_papers_table_and_fails_ci_tiny() {
    let tmp = temp_dir();
    let tiny = tmp.path().join("tiny");
    generate_tiny(&tiny, &["--records-only"]);

    // Four samples per split are nowhere near the paper's table.
    let out = run(&["stats", &path_str(&tiny), "--against", "paper"]);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(1), "{text}{}", stderr(&out));
    assert!(text.contains("OUTSIDE"), "{text}");
    assert!(text.contains("cell(s) outside tolerance"), "{text}");

    // The same dataset with records that reproduce the paper's table passes.
    write_paper_records(&tiny);
    let out = run(&["stats", &path_str(&tiny), "--against", "paper"]);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(0), "{text}{}", stderr(&out));
    assert!(text.contains("every cell within tolerance"), "{text}");
    assert!(text.contains("p2      test_share_pct"), "{text}");

    // The JSON form holds every cell: 6 columns x 3 means + 4 shares.
    let out = run(&["stats", &path_str(&tiny), "--against", "paper", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = json["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 22);
    let share_rounding = 0.06; // 1,000 records: each share is off by at most half a record
    for cell in cells {
        let limit = if cell["quantity"] == "test_share_pct" {
            share_rounding
        } else {
            1e-6
        };
        let deviation = cell["deviation"].as_f64().unwrap();
        assert!(deviation.abs() < limit, "{cell}");
    }

    // A tolerance tighter than the shares' rounding fails the same dataset.
    let out = run(&[
        "stats",
        &path_str(&tiny),
        "--against",
        "paper",
        "--share-tolerance",
        "0.001",
    ]);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn tolerance_flags_need_against() {
    let out = run(&["stats", ".", "--tolerance", "3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--against"), "{}", stderr(&out));
}
