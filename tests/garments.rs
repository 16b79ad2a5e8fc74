//! Garments with geometry change only the RGB image and the person mask: the label images and
//! label fields of a sample are byte-identical with clothes on and off, and with painted
//! clothing; the mask covers the body and, dressed, more than the body.

use std::path::Path;

use serde_json::Value;

use crate::util::*;

/// `manifests/ci-tiny.toml` with `lines` added to its `[appearance]`, written into `dir`.
fn tiny_with(dir: &Path, lines: &str) -> String {
    let text = std::fs::read_to_string(recipe("ci-tiny.toml")).unwrap();
    let text = text.replacen("clothing = true\n", "", 1);
    assert!(
        text.contains("[appearance]\n"),
        "ci-tiny.toml has an [appearance] table"
    );
    let text = text.replacen("[appearance]\n", &format!("[appearance]\n{lines}\n"), 1);
    let path = dir.join("recipe.toml");
    std::fs::write(&path, text).unwrap();
    path_str(&path)
}

fn generate(recipe: &str, out: &Path) {
    run_ok(&[
        "generate",
        "--recipe",
        recipe,
        "--out",
        &path_str(out),
        "--quiet",
    ]);
}

/// A record without what may change with clothing: the appearance, the RGB and mask files.
fn labels_of(record: &Value) -> Value {
    let mut r = record.clone();
    let object = r.as_object_mut().unwrap();
    object.remove("appearance");
    let files = object["files"].as_object_mut().unwrap();
    files.remove("rgb");
    files.remove("mask");
    r
}

fn read(root: &Path, record: &Value, kind: &str) -> Vec<u8> {
    std::fs::read(root.join(record["files"][kind]["path"].as_str().unwrap())).unwrap()
}

/// The mask's person pixels, and how many of them the body's IUV does not cover.
fn person_and_worn(root: &Path, record: &Value) -> (usize, usize) {
    let mask = image::open(root.join(record["files"]["mask"]["path"].as_str().unwrap()))
        .unwrap()
        .to_luma8();
    let iuv = image::open(root.join(record["files"]["iuv"]["path"].as_str().unwrap()))
        .unwrap()
        .to_rgb16();
    let mut person = 0;
    let mut worn = 0;
    for (m, body) in mask.pixels().zip(iuv.pixels()) {
        // IUV's first channel is the part index (0 background).
        let on_body = body.0[0] != 0;
        assert!(!on_body || m.0[0] == 255, "a body pixel outside the mask");
        person += usize::from(m.0[0] == 255);
        worn += usize::from(m.0[0] == 255 && !on_body);
    }
    (person, worn)
}

#[test]
fn labels_are_the_bodys_with_clothes_on_and_off() {
    let dir = temp_dir();
    let dressed = tiny_with(dir.path(), "clothing = true");
    let bare = {
        let sub = dir.path().join("bare");
        std::fs::create_dir(&sub).unwrap();
        tiny_with(&sub, "clothing = false")
    };
    let (on, off) = (dir.path().join("on"), dir.path().join("off"));
    generate(&dressed, &on);
    generate(&bare, &off);
    let mut rgb_differs = 0;
    let mut worn_pixels = 0;
    for split in ["train", "test"] {
        let (a, b) = (records(&on, split), records(&off, split));
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(labels_of(x), labels_of(y), "{split} {}", x["id"]);
            for kind in ["iuv", "depth", "distortion"] {
                assert!(
                    read(&on, x, kind) == read(&off, y, kind),
                    "{split} {} {kind}",
                    x["id"]
                );
            }
            rgb_differs += usize::from(read(&on, x, "rgb") != read(&off, y, "rgb"));
            worn_pixels += person_and_worn(&on, x).1;
            person_and_worn(&off, y);
            let garments = x["appearance"]["garments"].as_array().unwrap();
            assert_eq!(garments.len(), 2, "a top and a bottom: {garments:?}");
            for g in garments {
                assert!(g["ease_m"].as_f64().unwrap() > 0.0, "{g}");
            }
            assert_eq!(y["appearance"]["garments"], Value::Array(vec![]));
        }
    }
    assert!(rgb_differs > 0, "clothes changed no RGB image");
    assert!(
        worn_pixels > 0,
        "no garment reached beyond the body in any mask"
    );
}

/// Painted clothing draws what it always drew; geometry draws after it, so a sample's camera,
/// pose and labels are the same either way (where no rendered image rejected a draw, after which
/// the streams part).
#[test]
fn painted_and_geometric_clothing_share_every_label() {
    let dir = temp_dir();
    let geometry = tiny_with(dir.path(), "clothing = true\ngarments = \"geometry\"");
    let painted = {
        let sub = dir.path().join("painted");
        std::fs::create_dir(&sub).unwrap();
        tiny_with(&sub, "clothing = true\ngarments = \"painted\"")
    };
    let (g, p) = (dir.path().join("g"), dir.path().join("p"));
    generate(&geometry, &g);
    generate(&painted, &p);
    let mut compared = 0;
    for (x, y) in records(&g, "train").iter().zip(&records(&p, "train")) {
        assert!(
            y["appearance"].get("garments").is_none(),
            "painted records name no garments"
        );
        assert!(x["appearance"]["hair_style"].is_string() && x["appearance"]["shoes"].is_string());
        if x["rejections"] != y["rejections"] {
            continue;
        }
        compared += 1;
        assert_eq!(labels_of(x), labels_of(y), "train {}", x["id"]);
        for kind in ["iuv", "depth", "distortion"] {
            assert!(
                read(&g, x, kind) == read(&p, y, kind),
                "train {} {kind}",
                x["id"]
            );
        }
        // Painted, the mask is exactly the body.
        assert_eq!(person_and_worn(&p, y).1, 0);
    }
    assert!(compared >= 2, "only {compared} samples drawn alike");
}

/// `pdhuman stats` prints what the people wear and the clothed margin; both are recomputed here
/// from the records and from the mask and IUV images read with the image crate.
#[test]
fn stats_prints_what_people_wear_and_the_clothed_margin() {
    let dir = temp_dir();
    let dressed = tiny_with(dir.path(), "clothing = true");
    let out = dir.path().join("on");
    generate(&dressed, &out);
    let printed = String::from_utf8(run_ok(&["stats", &path_str(&out)]).stdout).unwrap();
    let train = printed
        .split("train: what ")
        .nth(1)
        .unwrap_or_else(|| panic!("no wear figures for train in:\n{printed}"));
    let line = |name: &str| -> &str {
        train
            .lines()
            .find_map(|l| l.trim_start().strip_prefix(name))
            .unwrap_or_else(|| panic!("no `{name}` line in:\n{train}"))
            .trim()
    };

    let records = records(&out, "train");
    let n = records.len() as f64;
    let share = |count: usize| format!("{:.1} %", 100.0 * count as f64 / n);
    let mut garments = std::collections::BTreeMap::<String, usize>::new();
    for r in &records {
        for g in r["appearance"]["garments"].as_array().unwrap() {
            *garments
                .entry(g["type"].as_str().unwrap().to_string())
                .or_default() += 1;
        }
    }
    let expected: Vec<String> = garments
        .iter()
        .map(|(kind, &count)| format!("{kind} {}", share(count)))
        .collect();
    assert_eq!(line("garments"), expected.join(", "));
    let standing_off = records
        .iter()
        .filter(|r| {
            r["appearance"]["garments"]
                .as_array()
                .unwrap()
                .iter()
                .any(|g| g["ease_m"].as_f64().unwrap() > 0.01)
        })
        .count();
    assert!(
        line("ease").starts_with(&share(standing_off)),
        "{}",
        line("ease")
    );

    let mut margins: Vec<f64> = records
        .iter()
        .map(|r| {
            let (person, worn) = person_and_worn(&out, r);
            worn as f64 / person as f64
        })
        .collect();
    margins.sort_by(f64::total_cmp);
    let median = margins[((margins.len() - 1) as f64 * 0.5).round() as usize];
    assert!(median > 0.0, "dressed people cover more than their body");
    let margin = line("margin");
    assert!(
        margin.contains(&format!("median {median:.3},")) && margin.ends_with("outside the mask: 0"),
        "{margin} (expected median {median:.3})"
    );
}
