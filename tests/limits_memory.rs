//! What a load holds, measured: a global allocator records the peak of live heap bytes.
//! The caps act while the document is parsed (a demonstration far beyond
//! `max_samples_per_demo` is refused having stored no more than the cap's worth of
//! rows); loading holds little more than the model keeps, whatever its shape; a value
//! that is not kept is never built; a CSV record held is at most `max_line_bytes`
//! whatever its quotes. (The tests of this binary take turns, so nothing else
//! allocates meanwhile.)

use btr::model::{load_file_with_limits, load_str_with_limits};
use btr::Limits;
use proptest::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

struct Peak;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static TURN: Mutex<()> = Mutex::new(());

unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(live, Ordering::Relaxed);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // As a new block and the old one freed after: the copy's peak.
        let live = LIVE.fetch_add(new_size, Ordering::Relaxed) + new_size;
        PEAK.fetch_max(live, Ordering::Relaxed);
        let out = System.realloc(ptr, layout, new_size);
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        out
    }
}

#[global_allocator]
static GLOBAL: Peak = Peak;

/// This test's turn: the tests of this binary run one after the other.
fn turn() -> std::sync::MutexGuard<'static, ()> {
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

/// Peak of live heap bytes above the level at the start, while `f` runs.
fn peak_during<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let start = LIVE.load(Ordering::Relaxed);
    PEAK.store(start, Ordering::Relaxed);
    let value = f();
    (value, PEAK.load(Ordering::Relaxed).saturating_sub(start))
}

const MIB: usize = 1 << 20;

const CHANNELS: &str = r#"[{"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
                         {"name": "b", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
                         {"name": "v", "kind": "motor", "min": 0, "max": 1}]"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_huge_demonstration_is_refused_before_it_is_stored() {
    let _turn = turn();
    let rows = 1_000_000;
    let mut text = format!(r#"{{"channels": {CHANNELS}, "demos": [{{"sensors": ["#);
    for t in 0..rows {
        text += if t == 0 { "[0.5,0.5]" } else { ",[0.5,0.5]" };
    }
    text += "]}]}"; // no "motors": the whole document is read before that is noticed
    let dir = Path::new(".");

    // Control: under the defaults the rows are stored (16 bytes each) before the
    // missing field is found.
    let (result, uncapped) =
        peak_during(|| load_str_with_limits(&text, None, dir, &Limits::default()));
    let error = result.unwrap_err();
    assert!(error.message().contains("motors"), "{error}");
    assert!(uncapped > 15 * rows, "peak {uncapped} bytes");

    // Capped at 1,000 samples: refused at the 1,001st row, a few tens of KiB stored.
    let capped_limits = Limits {
        max_samples_per_demo: 1_000,
        ..Limits::default()
    };
    let (result, capped) = peak_during(|| load_str_with_limits(&text, None, dir, &capped_limits));
    let error = result.unwrap_err();
    assert!(error.message().contains("max_samples_per_demo"), "{error}");
    assert!(capped < 256 * 1024, "peak {capped} bytes with the cap");
}

/// Demonstrations of `sensors` + `motors` channels, inline or as one CSV file named by
/// every entry.
fn demo_set(
    dir: &Path,
    sensors: usize,
    motors: usize,
    demos: usize,
    samples: usize,
    csv: bool,
) -> PathBuf {
    let mut channels = Vec::new();
    for k in 0..sensors {
        channels.push(format!(
            r#"{{"name": "s{k}", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1}}"#
        ));
    }
    for m in 0..motors {
        channels.push(format!(
            r#"{{"name": "m{m}", "kind": "motor", "min": 0, "max": 1}}"#
        ));
    }
    let value = |t: usize, k: usize| ((t * 7 + k * 3) % 1000) as f64 / 1000.0;
    let row = |t: usize, from: usize, n: usize| -> Vec<String> {
        (from..from + n).map(|k| value(t, k).to_string()).collect()
    };
    let entries: Vec<String> = if csv {
        let names: Vec<String> = (0..sensors)
            .map(|k| format!("s{k}"))
            .chain((0..motors).map(|m| format!("m{m}")))
            .collect();
        let mut text = names.join(",") + "\n";
        for t in 0..samples {
            text += &row(t, 0, sensors + motors).join(",");
            text += "\n";
        }
        write(dir, "run.csv", &text);
        vec![r#"{"file": "run.csv"}"#.to_string(); demos]
    } else {
        (0..demos)
            .map(|_| {
                let rows = |from, n| -> String {
                    let rows: Vec<String> = (0..samples)
                        .map(|t| format!("[{}]", row(t, from, n).join(",")))
                        .collect();
                    rows.join(",")
                };
                format!(
                    r#"{{"sensors": [{}], "motors": [{}]}}"#,
                    rows(0, sensors),
                    rows(sensors, motors)
                )
            })
            .collect()
    };
    write(
        dir,
        "demos.json",
        &format!(
            r#"{{"channels": [{}], "demos": [{}]}}"#,
            channels.join(","),
            entries.join(",")
        ),
    )
}

#[test]
fn loading_holds_little_more_than_the_model_keeps() {
    let _turn = turn();
    let dir = tempfile::tempdir().unwrap();
    for (sensors, motors, demos, samples, csv) in [
        (1, 1, 20, 20_000, false),
        (8, 2, 300, 500, false),
        (1, 1, 100, 5_000, true),
        (40, 3, 30, 1_000, true),
    ] {
        let path = demo_set(dir.path(), sensors, motors, demos, samples, csv);
        let (model, peak) =
            peak_during(|| load_file_with_limits(&path, &Limits::default()).unwrap());
        let held = model.held_bytes() as usize;
        assert!(held > MIB, "{held}");
        assert!(
            peak < held + held / 4 + MIB,
            "{sensors}+{motors} channels, {demos} × {samples} ({}): peak {peak} bytes for {held} held",
            if csv { "CSV" } else { "inline" }
        );
        // A check holds as little.
        let (checked, peak) = peak_during(|| btr::model::check_file(&path).unwrap());
        assert!(checked.problems.is_empty(), "{:?}", checked.problems);
        assert!(
            peak < held + held / 4 + MIB,
            "check: peak {peak} for {held}"
        );
    }
}

#[test]
fn values_that_are_not_kept_are_not_built() {
    let _turn = turn();
    let dir = tempfile::tempdir().unwrap();
    let array = format!("[{}]", vec!["[0.5, {\"k\": \"text\"}]"; 500_000].join(","));
    assert!(array.len() > 10 * MIB);
    let inline = r#"{"sensors": [[0.1, 0.2], [0.3, 0.4]], "motors": [[0], [1]]"#;
    let documents = [
        format!(r#"{{"channels": {CHANNELS}, "params": {{"alpha": {array}}}}}"#),
        format!(r#"{{"channels": {CHANNELS}, "params": {{"alpah": {array}}}}}"#),
        format!(r#"{{"channels": {CHANNELS}, "extra": {array}}}"#),
        format!(
            r#"{{"channels": [{{"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1, "unit": {array}}},
                {{"name": "b", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1}},
                {{"name": "v", "kind": "motor", "min": 0, "max": 1}}]}}"#
        ),
        format!(r#"{{"channels": {CHANNELS}, "demos": [{inline}, "notes": {array}}}]}}"#),
        format!(r#"{{"channels": {CHANNELS}, "description": {array}, "demos": [{inline}}}]}}"#),
    ];
    for text in &documents {
        let path = write(dir.path(), "demos.json", text);
        let (result, peak) = peak_during(|| load_file_with_limits(&path, &Limits::default()));
        assert!(
            peak < 2 * MIB,
            "peak {peak} bytes: {:?}",
            result.map(|m| m.demo_count())
        );
        let (result, peak) = peak_during(|| btr::model::check_file(&path));
        let problems = result.map(|c| c.problems.len());
        assert!(peak < 2 * MIB, "check: peak {peak} bytes, {problems:?}");
    }
}

#[test]
fn a_million_unknown_keys_are_counted_not_kept() {
    let _turn = turn();
    let dir = tempfile::tempdir().unwrap();
    let keys: Vec<String> = (0..1_000_000).map(|i| format!("\"key{i}\": {i}")).collect();
    let text = format!(
        r#"{{"channels": {CHANNELS}, "params": {{{}}}}}"#,
        keys.join(",")
    );
    let path = write(dir.path(), "demos.json", &text);
    drop((keys, text));
    let (checked, peak) = peak_during(|| btr::model::check_file(&path).unwrap());
    assert!(checked.problems.len() <= btr::io::demo_set::MAX_LISTED + 1);
    assert!(peak < 2 * MIB, "peak {peak} bytes");
}

/// A 2 MiB CSV of short rows with quotes at `quotes` (row, offset in the row), read
/// with max_line_bytes 64 KiB and at most 100 rows: the result and the peak.
fn quoted_csv(quotes: &[(usize, usize)]) -> (btr::Result<btr::Demonstration>, usize) {
    let mut text = String::from("t,a,b,v\n").into_bytes();
    while text.len() < 2 << 20 {
        text.extend_from_slice(b"12,0.5,0.5,0.1\n");
    }
    for (row, offset) in quotes {
        text[8 + 15 * row + offset] = b'"';
    }
    let limits = Limits {
        max_line_bytes: 64 << 10,
        max_samples_per_demo: 100,
        ..Limits::default()
    };
    peak_during(|| btr::io::csv::parse_demonstration(&text, "run", &["a", "b"], &["v"], &limits))
}

#[test]
fn a_stray_quote_then_an_opening_one_hold_one_record_at_most() {
    let _turn = turn();
    // Row 5's quote is a character of its field; row 10's opens a field never closed.
    let (result, peak) = quoted_csv(&[(5, 1), (10, 0)]);
    let error = result.unwrap_err();
    assert!(error.message().contains("line 12"), "{error}");
    assert!(error.message().contains("max_line_bytes"), "{error}");
    assert!(peak < 3 * (64 << 10) + 128 * 1024, "peak {peak} bytes");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Quotes at field starts and inside fields among the first hundred rows of a
    /// 2 MiB CSV (a stray quote inside a field, then one opening a field that is never
    /// closed, made a line guard of its own lose track): whatever the parser makes of
    /// them, it holds one record of at most max_line_bytes (and at most 100 rows).
    #[test]
    fn a_csv_record_held_is_bounded_whatever_its_quotes(
        quotes in prop::collection::vec((0usize..100, prop::sample::select(vec![0usize, 1, 3, 4, 7, 8, 11, 12])), 1..6),
    ) {
        let _turn = turn();
        let (result, peak) = quoted_csv(&quotes);
        prop_assert!(result.is_err());
        prop_assert!(peak < 3 * (64 << 10) + 128 * 1024, "peak {} bytes: {:?}", peak, result);
    }
}
