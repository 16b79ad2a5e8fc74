//! Findings, per-check tallies and the report's text and JSON forms.
//!
//! Every comparison is scored as `error / tolerance`: above 1 it fails. Each check keeps its worst
//! score, so a passing check still shows how close it came, and a failing one names the sample,
//! pixel, value and expectation that failed worst.
//!
//! The text form is for a person: one line per check of at most [`MAX_LINE_CHARS`] characters,
//! counts as integers, numbers shortened, and the worst item. The JSON form holds the rest:
//! every failed item's worst finding, per-file statistics and notes on what was not compared.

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

/// The longest line the text report prints for a check.
pub const MAX_LINE_CHARS: usize = 160;

/// Where a line says the rest of its check is.
const MORE_IN_JSON: &str = "; more in --json";

/// Characters of a line kept for its worst item before statistics are added (a passing check's
/// closest call is left out when less room is left).
const MIN_WORST_CHARS: usize = 50;

/// Failed items whose findings the JSON report lists per check; the counts cover all of them.
pub const MAX_FAILURES_LISTED: usize = 1000;

/// A statistic a check reports beside its counts (Zolly parity's mean and worst differences).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stat {
    pub name: String,
    pub value: StatValue,
}

impl Stat {
    pub fn count(name: impl Into<String>, value: u64) -> Self {
        Stat {
            name: name.into(),
            value: StatValue::Count(value),
        }
    }

    pub fn number(name: impl Into<String>, value: f64) -> Self {
        Stat {
            name: name.into(),
            value: StatValue::Number(value),
        }
    }
}

/// A count (printed as an integer) or a measured number; either is a plain JSON number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum StatValue {
    Count(u64),
    Number(f64),
}

impl std::fmt::Display for StatValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StatValue::Count(n) => write!(f, "{n}"),
            StatValue::Number(x) => f.write_str(&short_number(*x)),
        }
    }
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
    /// Statistics the text report prints on the check's line.
    pub stats: Vec<Stat>,
    /// Statistics per file or item, in the JSON report only.
    pub details: Vec<Stat>,
    /// The worst finding of every failed item, in item order (at most [`MAX_FAILURES_LISTED`]).
    pub failures: Vec<Finding>,
    /// What was not compared and why, in the JSON report only.
    pub notes: Vec<String>,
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
            details: Vec::new(),
            failures: Vec::new(),
            notes: Vec::new(),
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
            if let Some(finding) = &probe.worst
                && self.failures.len() < MAX_FAILURES_LISTED
            {
                self.failures.push(finding.clone());
            }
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

    /// The check's line of the text report: name, verdict, counts, the statistics that fit, the
    /// worst (or, passing, the closest) item shortened to fit, and where the rest is.
    fn line(&self, width: usize) -> String {
        let mut head = format!("{:<width$}", self.name);
        if let Some(reason) = &self.skipped {
            head.push_str(&format!("skipped ({reason})"));
            return truncate(&head, MAX_LINE_CHARS);
        }
        let total = self.passed + self.failed;
        if self.ok() {
            head.push_str(&format!("ok   {total} {}", self.unit));
        } else {
            head.push_str(&format!(
                "FAIL {} of {total} {} failed",
                self.failed, self.unit
            ));
        }
        let more = self.failed.saturating_sub(1);
        let mut tail = if more > 0 {
            format!("; {more} more failed: --json")
        } else if !self.details.is_empty() || !self.notes.is_empty() {
            MORE_IN_JSON.to_string()
        } else {
            String::new()
        };
        // A failing check always names its worst item (shortened to fit); a passing one names
        // its closest call when there is one (an exact match is none) and room is left.
        let worst = self
            .worst
            .as_ref()
            .filter(|w| !self.ok() || w.score != Some(0.0))
            .map(|w| {
                let label = if self.ok() { "closest" } else { "worst" };
                let mut text = format!("; {label}: {}", w.sample);
                if let Some([col, row]) = w.pixel {
                    text.push_str(&format!(" pixel ({col}, {row})"));
                }
                text.push_str(&format!(" {} = {}", w.what, short_numbers(&w.value)));
                if !w.expected.is_empty() {
                    text.push_str(&format!(", expected {}", short_numbers(&w.expected)));
                }
                text
            });
        let reserved = match &worst {
            Some(w) if !self.ok() => chars(w).min(MIN_WORST_CHARS),
            _ => 0,
        };
        // Statistics in order while they fit; the JSON report has them all.
        let tail_room = chars(&tail).max(chars(MORE_IN_JSON));
        let mut fixed = head;
        for s in &self.stats {
            let part = format!("; {} {}", s.name, s.value);
            if chars(&fixed) + chars(&part) + reserved + tail_room > MAX_LINE_CHARS {
                if tail.is_empty() {
                    tail = MORE_IN_JSON.to_string();
                }
                break;
            }
            fixed.push_str(&part);
        }
        if let Some(worst) = worst {
            let room = MAX_LINE_CHARS.saturating_sub(chars(&fixed) + chars(&tail));
            if !self.ok() || room >= MIN_WORST_CHARS.min(chars(&worst)) {
                fixed.push_str(&truncate(&worst, room));
            }
        }
        fixed.push_str(&tail);
        fixed
    }
}

fn chars(text: &str) -> usize {
    text.chars().count()
}

/// `text`, or its first characters and `...` when it is longer than `max` characters.
fn truncate(text: &str, max: usize) -> String {
    if chars(text) <= max {
        return text.to_string();
    }
    if max < 3 {
        return String::new();
    }
    let mut short: String = text.chars().take(max - 3).collect();
    short.push_str("...");
    short
}

/// A number with at most six significant digits: plain from 0.001 to a million, else in
/// scientific notation (`5.55e-16`).
fn short_number(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return x.to_string();
    }
    let magnitude = x.abs().log10().floor();
    if (-3.0..6.0).contains(&magnitude) {
        let decimals = (5.0 - magnitude).max(0.0) as usize;
        let text = format!("{x:.decimals$}");
        let text = if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.')
        } else {
            &text
        };
        text.to_string()
    } else {
        let text = format!("{x:.2e}");
        match text.split_once('e') {
            Some((mantissa, exponent)) => {
                let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
                format!("{mantissa}e{exponent}")
            }
            None => text,
        }
    }
}

/// `text` with every decimal number in it (a word with a `.` or an exponent, brackets and commas
/// around it kept) shortened by [`short_number`]; ids and integers stay as they are.
fn short_numbers(text: &str) -> String {
    text.split(' ')
        .map(|word| {
            let core = word.trim_start_matches(['[', '(']);
            let lead = &word[..word.len() - core.len()];
            let core = core.trim_end_matches([',', ']', ')', ';']);
            let rest = &word[lead.len() + core.len()..];
            let decimal = core.contains(['.', 'e', 'E']);
            match core.parse::<f64>() {
                Ok(x) if decimal && x.is_finite() => format!("{lead}{}{rest}", short_number(x)),
                _ => word.to_string(),
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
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

    /// A header, one line per check (at most [`MAX_LINE_CHARS`] characters), then
    /// `N passed, M failed`.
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
            out.push_str(&c.line(width));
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
    fn numbers_are_shortened_to_six_significant_digits_and_ids_kept() {
        assert_eq!(short_number(0.2761822265350072), "0.276182");
        assert_eq!(short_number(319.3906525281224), "319.391");
        assert_eq!(short_number(-0.44940173528410926), "-0.449402");
        assert_eq!(short_number(5.551115123125783e-16), "5.55e-16");
        assert_eq!(short_number(1e-9), "1e-9");
        assert_eq!(short_number(54.0), "54");
        assert_eq!(
            short_numbers("0.27616846561431885 ± 2.761822265350072e-5 at [0.8376584649085999, 1]"),
            "0.276168 ± 2.76e-5 at [0.837658, 1]"
        );
        assert_eq!(
            short_numbers("train/00000002 pixel (51, 90)"),
            "train/00000002 pixel (51, 90)"
        );
        assert_eq!(StatValue::Count(3589).to_string(), "3589");
        assert_eq!(StatValue::Number(0.0084301).to_string(), "0.0084301");
    }

    #[test]
    fn a_line_fits_160_characters_with_its_worst_item_and_a_pointer_to_json() {
        let mut c = CheckResult::new("zolly_parity", "samples");
        for i in 0..3 {
            let mut p = Probe::new(format!("train/0000000{i}"));
            p.close(
                &format!(
                    "a long description of what was compared, {}",
                    "x".repeat(150)
                ),
                Some([52, 68]),
                0.006557377049180328 * f64::from(i + 2),
                0.0,
                1e-3,
            );
            c.add(p);
        }
        c.stats = vec![
            Stat::number("mean |d_zolly - d_ours|", 0.008430123),
            Stat::count("interior crop pixels", 3589),
        ];
        let line = c.line(17);
        assert!(line.chars().count() <= MAX_LINE_CHARS, "{line}");
        assert!(
            line.starts_with(
                "zolly_parity     FAIL 3 of 3 samples failed; mean |d_zolly - d_ours| 0.00843012; \
                 worst: train/00000002 pixel (52, 68) a long"
            ),
            "{line}"
        );
        assert!(line.ends_with("...; 2 more failed: --json"), "{line}");

        let json: serde_json::Value = serde_json::to_value(&c).unwrap();
        assert_eq!(json["failures"].as_array().unwrap().len(), 3);
        assert_eq!(json["failures"][2]["sample"], "train/00000002");
        assert_eq!(json["stats"][1]["value"], 3589);

        // A passing check: its counts as integers; per-file details only in the JSON report.
        let mut files = CheckResult::new("humandata", "files");
        files.add(Probe::new("humandata/pdhuman_train.npz"));
        files.stats = vec![Stat::count("smpl_54 joints (of 54)", 54)];
        files.details = (0..14)
            .map(|i| Stat::count(format!("file {i} smpl_54 joints of 54"), 54))
            .collect();
        assert_eq!(
            files.line(17),
            "humandata        ok   1 files; smpl_54 joints (of 54) 54; more in --json"
        );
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
