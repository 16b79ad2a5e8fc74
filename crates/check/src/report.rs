//! Findings, per-check tallies and the report's text and JSON forms.
//!
//! Every comparison is scored as `error / tolerance`: above 1 it fails. Each check keeps its worst
//! score, so a passing check still shows how close it came, and a failing one names the sample,
//! pixel, value and expectation that failed worst.

use std::fmt::Write as _;

use serde::Serialize;

/// One comparison: where, what, the value found and what was expected.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// `split/id` of the sample, or the file the finding is about.
    pub sample: String,
    /// `[col, row]` for image comparisons.
    pub pixel: Option<[u32; 2]>,
    pub what: String,
    pub value: String,
    pub expected: String,
    /// `error / tolerance` (null for a failure that has no size, such as a missing file).
    pub score: Option<f64>,
}

impl Finding {
    fn rank(&self) -> f64 {
        self.score.unwrap_or(f64::INFINITY)
    }

    pub fn failed(&self) -> bool {
        self.rank() > 1.0
    }
}

/// The comparisons of one item (a sample, a file) under one check.
#[derive(Debug, Clone)]
pub struct Probe {
    item: String,
    failed: bool,
    worst: Option<Finding>,
}

/// `error / tolerance`, with NaN and a zero tolerance handled: NaN never passes.
fn score(error: f64, tolerance: f64) -> f64 {
    if error.is_nan() {
        f64::INFINITY
    } else if error == 0.0 {
        0.0
    } else {
        error / tolerance
    }
}

impl Probe {
    pub fn new(item: impl Into<String>) -> Self {
        Probe {
            item: item.into(),
            failed: false,
            worst: None,
        }
    }

    pub fn failed(&self) -> bool {
        self.failed
    }

    pub fn worst(&self) -> Option<&Finding> {
        self.worst.as_ref()
    }

    fn record(&mut self, rank: f64, make: impl FnOnce(String) -> Finding) {
        if rank > 1.0 {
            self.failed = true;
        }
        if self.worst.as_ref().is_none_or(|w| rank > w.rank()) {
            self.worst = Some(make(self.item.clone()));
        }
    }

    /// `|value - expected| <= tolerance`.
    pub fn close(
        &mut self,
        what: &str,
        pixel: Option<[u32; 2]>,
        value: f64,
        expected: f64,
        tolerance: f64,
    ) -> bool {
        let s = score((value - expected).abs(), tolerance);
        self.record(s, |sample| Finding {
            sample,
            pixel,
            what: what.to_string(),
            value: value.to_string(),
            expected: format!("{expected} ± {tolerance:e}"),
            score: s.is_finite().then_some(s),
        });
        s <= 1.0
    }

    /// `|value - expected| <= relative * |expected|`.
    pub fn rel(
        &mut self,
        what: &str,
        pixel: Option<[u32; 2]>,
        value: f64,
        expected: f64,
        relative: f64,
    ) -> bool {
        let s = score((value - expected).abs(), relative * expected.abs());
        self.record(s, |sample| Finding {
            sample,
            pixel,
            what: what.to_string(),
            value: value.to_string(),
            expected: format!("{expected} (relative tolerance {relative:e})"),
            score: s.is_finite().then_some(s),
        });
        s <= 1.0
    }

    /// `lo <= value <= hi`.
    pub fn within(&mut self, what: &str, value: f64, [lo, hi]: [f64; 2]) -> bool {
        let ok = (lo..=hi).contains(&value);
        self.require(what, None, ok, || {
            (value.to_string(), format!("in [{lo}, {hi}]"))
        });
        ok
    }

    /// Exact equality, for counts, flags, ids and bit-exact floats.
    pub fn equal<T: PartialEq + std::fmt::Debug>(
        &mut self,
        what: &str,
        pixel: Option<[u32; 2]>,
        value: T,
        expected: T,
    ) -> bool {
        let ok = value == expected;
        self.require(what, pixel, ok, || {
            (format!("{value:?}"), format!("{expected:?}"))
        });
        ok
    }

    /// A failure about another sample than this probe's item (a row of a HumanData file, a
    /// protocol member), so the report names that sample.
    pub fn fail_for(&mut self, sample: String, what: &str, value: String, expected: String) {
        self.record(f64::INFINITY, |_| Finding {
            sample,
            pixel: None,
            what: what.to_string(),
            value,
            expected,
            score: None,
        });
    }

    /// A pass/fail condition; `describe` gives (value, expected) and runs only when needed.
    pub fn require(
        &mut self,
        what: &str,
        pixel: Option<[u32; 2]>,
        ok: bool,
        describe: impl FnOnce() -> (String, String),
    ) {
        if ok {
            self.record(0.0, |sample| Finding {
                sample,
                pixel,
                what: what.to_string(),
                value: "as expected".into(),
                expected: String::new(),
                score: Some(0.0),
            });
        } else {
            let (value, expected) = describe();
            self.record(f64::INFINITY, |sample| Finding {
                sample,
                pixel,
                what: what.to_string(),
                value,
                expected,
                score: None,
            });
        }
    }
}

/// A statistic a check reports beside its counts (Zolly parity's mean and worst differences).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stat {
    pub name: String,
    pub value: f64,
}

/// One check over the whole dataset.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckResult {
    pub name: &'static str,
    /// What one counted item is (`samples`, `files`, ...).
    pub unit: &'static str,
    pub passed: usize,
    pub failed: usize,
    /// Why the check did not run, when it did not.
    pub skipped: Option<String>,
    pub worst: Option<Finding>,
    pub stats: Vec<Stat>,
}

impl CheckResult {
    pub fn new(name: &'static str, unit: &'static str) -> Self {
        CheckResult {
            name,
            unit,
            passed: 0,
            failed: 0,
            skipped: None,
            worst: None,
            stats: Vec::new(),
        }
    }

    pub fn skipped(name: &'static str, unit: &'static str, reason: &str) -> Self {
        CheckResult {
            skipped: Some(reason.to_string()),
            ..CheckResult::new(name, unit)
        }
    }

    /// Counts one item; ties keep the earlier worst finding so the report is deterministic.
    pub fn add(&mut self, probe: Probe) {
        if probe.failed {
            self.failed += 1;
        } else {
            self.passed += 1;
        }
        if let Some(finding) = probe.worst
            && self
                .worst
                .as_ref()
                .is_none_or(|w| finding.rank() > w.rank())
        {
            self.worst = Some(finding);
        }
    }

    pub fn ok(&self) -> bool {
        self.failed == 0
    }
}

/// The checker's verdict on a dataset.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub dataset: String,
    /// Samples whose per-sample checks ran (all, or the first N per split with `--samples`).
    pub samples_checked: usize,
    /// Every pixel was ray-cast (`--full`), rather than a sample of pixels.
    pub full: bool,
    pub checks: Vec<CheckResult>,
    pub passed: usize,
    pub failed: usize,
}

impl Report {
    pub fn new(
        dataset: String,
        samples_checked: usize,
        full: bool,
        checks: Vec<CheckResult>,
    ) -> Self {
        let ran = checks.iter().filter(|c| c.skipped.is_none());
        let failed = ran.clone().filter(|c| !c.ok()).count();
        let passed = ran.count() - failed;
        Report {
            dataset,
            samples_checked,
            full,
            checks,
            passed,
            failed,
        }
    }

    /// True when every check that ran passed.
    pub fn ok(&self) -> bool {
        self.failed == 0
    }

    /// One line per check, then `N passed, M failed`.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let mode = if self.full {
            "every pixel"
        } else {
            "sampled pixels"
        };
        let _ = writeln!(
            out,
            "pdhuman check {}: {} samples, {mode}",
            self.dataset, self.samples_checked
        );
        // One column wider than the longest name, so every name stays apart from its verdict.
        let width = self.checks.iter().map(|c| c.name.len()).max().unwrap_or(0) + 1;
        for c in &self.checks {
            let _ = write!(out, "{:<width$}", c.name);
            if let Some(reason) = &c.skipped {
                let _ = writeln!(out, "skipped ({reason})");
                continue;
            }
            let verdict = if c.ok() { "ok  " } else { "FAIL" };
            let _ = write!(
                out,
                "{verdict} {:>6} passed {:>6} failed {}",
                c.passed, c.failed, c.unit
            );
            for s in &c.stats {
                let _ = write!(out, "; {} {:.3e}", s.name, s.value);
            }
            if let Some(w) = &c.worst {
                let label = if c.ok() { "closest" } else { "worst" };
                let _ = write!(out, "; {label}: {}", w.sample);
                if let Some([col, row]) = w.pixel {
                    let _ = write!(out, " pixel ({col}, {row})");
                }
                let _ = write!(out, " {} = {}", w.what, w.value);
                if !w.expected.is_empty() {
                    let _ = write!(out, ", expected {}", w.expected);
                }
            }
            out.push('\n');
        }
        let _ = writeln!(out, "{} passed, {} failed", self.passed, self.failed);
        out
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerances_decide_and_the_worst_is_kept() {
        let mut p = Probe::new("train/00000001");
        assert!(p.close("depth", Some([3, 4]), 1.00005, 1.0, 1e-4));
        assert!(!p.failed());
        assert!(!p.rel("distortion", Some([5, 6]), 1.01, 1.0, 1e-5));
        assert!(
            p.close("depth", Some([1, 1]), 2.0, 2.0, 0.0),
            "an exact match passes a zero tolerance"
        );
        assert!(
            !p.close("depth", Some([1, 1]), f64::NAN, 2.0, 1.0),
            "NaN never passes"
        );
        let mut c = CheckResult::new("images", "samples");
        c.add(p);
        c.add(Probe::new("train/00000002"));
        assert_eq!((c.passed, c.failed), (1, 1));
        let w = c.worst.unwrap();
        // NaN (no score) outranks the finite distortion failure.
        assert_eq!(
            (w.sample.as_str(), w.what.as_str(), w.score),
            ("train/00000001", "depth", None)
        );
    }

    #[test]
    fn relative_scores_are_error_over_tolerance() {
        let mut p = Probe::new("s");
        p.rel("x", None, 1.02, 1.0, 1e-2);
        let s = p.worst.unwrap().score.unwrap();
        assert!((s - 2.0).abs() < 1e-9, "{s}");
    }

    #[test]
    fn text_ends_with_the_totals_line_and_skips_are_not_counted() {
        let mut ok = CheckResult::new("camera", "samples");
        ok.add(Probe::new("a"));
        let mut bad = CheckResult::new("tau", "samples");
        let mut p = Probe::new("test/00000002");
        p.equal("tau", None, 1.5, 1.25);
        bad.add(p);
        let skipped = CheckResult::skipped("images", "samples", "records-only dataset");
        let report = Report::new("d".into(), 1, false, vec![ok, bad, skipped]);
        let text = report.to_text();
        assert_eq!(text.lines().last(), Some("1 passed, 1 failed"));
        assert_eq!(text.matches(" passed, ").count(), 1);
        assert!(
            text.contains("test/00000002 tau = 1.5, expected 1.25"),
            "{text}"
        );
        assert!(!report.ok());
        let json: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
        assert_eq!(json["failed"], 1);
        assert_eq!(json["checks"][1]["worst"]["sample"], "test/00000002");
    }

    #[test]
    fn the_longest_check_name_stays_apart_from_its_verdict() {
        let short = CheckResult::new("tau", "samples");
        let long = CheckResult::new("weak_perspective", "samples");
        let text = Report::new("d".into(), 0, false, vec![short, long]).to_text();
        assert!(text.contains("\nweak_perspective ok "), "{text}");
        assert!(text.contains("\ntau              ok "), "{text}");
    }
}
