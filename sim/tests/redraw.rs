//! `btr-sim redraw` draws the pictures of the parameter studies and of the
//! comparison again from the JSON files their runs wrote: the same pictures as
//! the runs drew, and an error naming the file for a JSON it cannot read.

mod common;

use common::{btr_sim, png_size, svg_document};
use std::path::Path;

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn run(args: &[&str]) -> String {
    let out = btr_sim(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "btr-sim {args:?}: {stderr}");
    stderr
}

fn refused(args: &[&str]) -> String {
    let out = btr_sim(args);
    assert!(!out.status.success(), "btr-sim {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn bytes(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_run_redrawn_from_its_json_gives_the_pictures_the_run_drew() {
    let dir = tempfile::tempdir().unwrap();
    let (ran, redrawn) = (dir.path().join("ran"), dir.path().join("redrawn"));
    // rate lines (Fig. 8), the cheapest study
    run(&[
        "sweep",
        "--figure",
        "8",
        "--trials",
        "1",
        "--selections",
        "1",
        "-o",
        s(&ran),
    ]);
    // outcome bars: a small comparison, its JSON line kept as compare.jsonl
    let out = btr_sim(&[
        "compare",
        "--task",
        "look",
        "--trials",
        "2",
        "--demos",
        "2",
        "--gp-points",
        "20",
        "--gp-fit-points",
        "10",
        "--json",
        "--plot",
        s(&ran.join("compare.png")),
        "--plot",
        s(&ran.join("compare.svg")),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::create_dir(&redrawn).unwrap();
    std::fs::write(redrawn.join("compare.jsonl"), &out.stdout).unwrap();
    std::fs::copy(
        ran.join("fig8-dead-end-theta-tau.json"),
        redrawn.join("fig8-dead-end-theta-tau.json"),
    )
    .unwrap();
    run(&["redraw", s(&redrawn)]);
    for name in ["fig8-dead-end-theta-tau", "compare"] {
        for ext in ["png", "svg"] {
            let picture = format!("{name}.{ext}");
            assert!(
                bytes(&ran.join(&picture)) == bytes(&redrawn.join(&picture)),
                "{picture}: the redrawn picture differs from the run's"
            );
        }
    }
}

/// The committed results, copied to a scratch folder.
fn committed_results(dir: &Path) {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    for entry in std::fs::read_dir(&results).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        if name.ends_with(".json") || name == "compare.jsonl" {
            std::fs::copy(&path, dir.join(&name)).unwrap();
        }
    }
}

#[test]
fn the_committed_results_redraw_into_readable_pictures() {
    let dir = tempfile::tempdir().unwrap();
    committed_results(dir.path());
    let stderr = run(&["redraw", s(dir.path())]);
    assert_eq!(stderr.lines().count(), 7, "{stderr}");
    for name in [
        "fig5-look-theta-tau",
        "fig6-dead-end-demos",
        "fig8-dead-end-theta-tau",
        "fig10-go-to-room-theta-i",
        "fig11-complex-parameters",
        "fig13-complex-demo-count",
        "compare",
    ] {
        let (width, height) = png_size(&dir.path().join(format!("{name}.png")));
        // readable at a screen's width: at most three panels of 520 pixels a row
        assert!(
            width <= 1600 && height <= 1200,
            "{name}: {width} × {height}"
        );
        let svg = std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap();
        svg_document(&svg);
    }
    // the comparison in two rows of three panels, saying what its controllers are
    let svg = std::fs::read_to_string(dir.path().join("compare.svg")).unwrap();
    for text in [
        "DGP: a Gaussian process",
        "RaGP: a Gaussian process",
        "RpGP: one Gaussian process",
    ] {
        assert!(svg.contains(text), "compare.svg does not say '{text}'");
    }
    let fig11 = std::fs::read_to_string(dir.path().join("fig11-complex-parameters.svg")).unwrap();
    assert!(fig11.contains("the value the paper chose"));
}

#[test]
fn the_committed_pictures_are_what_their_json_draws() {
    // Pictures are laid out with the font's measures: compared only with the
    // font the suite installs (fonts-dejavu-core), as the committed ones were drawn.
    let font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
    if std::env::var_os("BTR_SIM_FONT").is_some() || !Path::new(font).is_file() {
        eprintln!("not compared: the pictures are drawn with another font than {font}");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    committed_results(dir.path());
    run(&["redraw", s(dir.path())]);
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    for entry in std::fs::read_dir(dir.path()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "svg") {
            let name = path.file_name().unwrap();
            assert!(
                bytes(&path) == bytes(&results.join(name)),
                "sim/results/{}: not what `btr-sim redraw sim/results` draws from its JSON today; redraw and commit it",
                name.to_string_lossy()
            );
        }
    }
}

#[test]
fn a_json_file_that_cannot_be_read_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let empty = refused(&["redraw", s(dir.path())]);
    assert!(empty.contains("compare.jsonl"), "{empty}");
    let missing = dir.path().join("nowhere");
    assert!(refused(&["redraw", s(&missing)]).contains("not a folder"));

    let fig11 = dir.path().join("fig11-complex-parameters.json");
    std::fs::write(
        &fig11,
        r#"{"run": {"trials": 1, "selections": 1, "seed": 1, "record_seed": 1},
            "bars": [{"panel": "α", "label": "0", "summary": {"task": "complex", "counts": {"flying": 1}}}]}"#,
    )
    .unwrap();
    let err = refused(&["redraw", s(dir.path())]);
    assert!(err.contains(s(&fig11)) && err.contains("'flying'"), "{err}");

    std::fs::write(&fig11, "{").unwrap();
    assert!(refused(&["redraw", s(dir.path())]).contains(s(&fig11)));
    std::fs::remove_file(&fig11).unwrap();

    let compare = dir.path().join("compare.jsonl");
    std::fs::write(
        &compare,
        "\n{\"task\": \"look-9\", \"trials\": 1, \"seed\": 1, \"record_seed\": 1, \"demos\": 1, \"controllers\": {}}\n",
    )
    .unwrap();
    let err = refused(&["redraw", s(dir.path())]);
    assert!(err.contains("line 2") && err.contains("'look-9'"), "{err}");
}
