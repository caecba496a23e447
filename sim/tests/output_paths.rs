//! Every picture-writing command checks its output path before it simulates anything:
//! a wrong extension, a file where a folder should be or a folder that cannot be
//! written is refused at once, naming the path, with nothing printed on stdout.

mod common;

use common::btr_sim;
use std::path::Path;

/// Runs `btr-sim args`, which must fail at once: non-zero status, nothing on stdout
/// (no table, no "Recording …"), one error line naming every one of `parts`.
fn refused(args: &[&str], parts: &[&str]) {
    let out = btr_sim(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "btr-sim {args:?} succeeded");
    assert!(
        out.stdout.is_empty(),
        "btr-sim {args:?} printed: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert_eq!(stderr.lines().count(), 1, "btr-sim {args:?}: {stderr}");
    for part in parts {
        assert!(stderr.contains(part), "'{part}' not in: {stderr}");
    }
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn a_picture_name_without_png_or_svg_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let jpg = dir.path().join("x.jpg");
    let jpg = s(&jpg);
    refused(
        &["traces", "--task", "look", "-o", jpg],
        &[jpg, ".png or .svg"],
    );
    refused(
        &["eval", "--task", "look", "--traces", jpg],
        &[jpg, ".png or .svg"],
    );
    refused(
        &["posterior", "--task", "look", "-o", jpg],
        &[jpg, ".png or .svg"],
    );
    refused(
        &["compare", "--task", "look", "--plot", jpg],
        &[jpg, ".png or .svg"],
    );
    // No extension at all: a folder given for a picture.
    refused(
        &["traces", "--task", "look", "-o", s(dir.path())],
        &[".png or .svg"],
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_picture_under_a_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.txt");
    std::fs::write(&file, "not a folder").unwrap();
    let picture = file.join("x.png");
    let picture = s(&picture);
    for args in [
        &["traces", "--task", "look", "-o", picture][..],
        &["eval", "--task", "look", "--traces", picture],
        &["posterior", "--task", "look", "-o", picture],
        &["compare", "--task", "look", "--plot", picture],
    ] {
        refused(args, &[picture, "notes.txt", "not a folder"]);
    }
}

#[test]
fn a_picture_folder_under_a_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.txt");
    std::fs::write(&file, "not a folder").unwrap();
    let sub = file.join("pictures");
    let sub = s(&sub);
    refused(&["demo", "-o", sub], &[sub, "not a folder"]);
    refused(
        &["sweep", "--figure", "5", "-o", s(&file)],
        &["notes.txt", "not a folder"],
    );
    refused(
        &["compare", "--task", "look", "--traces", sub],
        &[sub, "not a folder"],
    );
}

#[test]
fn a_folder_that_cannot_be_written_is_refused() {
    // /proc takes no new files, whoever asks.
    refused(
        &["traces", "--task", "look", "-o", "/proc/traces.png"],
        &["/proc", "cannot write"],
    );
    refused(
        &["demo", "-o", "/proc/pictures"],
        &["/proc", "cannot write"],
    );
    // A folder without write permission (root may write there anyway).
    let dir = tempfile::tempdir().unwrap();
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    let mut permissions = std::fs::metadata(&locked).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut permissions, 0o555);
    std::fs::set_permissions(&locked, permissions).unwrap();
    if tempfile::tempfile_in(&locked).is_err() {
        let picture = locked.join("x.png");
        refused(
            &["traces", "--task", "look", "-o", s(&picture)],
            &["locked", "cannot write"],
        );
    }
}

#[test]
fn a_picture_in_a_folder_yet_to_be_made_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let picture = dir.path().join("new/sub/traces.svg");
    let out = btr_sim(&[
        "traces",
        "--task",
        "look",
        "--demos",
        "1",
        "--trials",
        "1",
        "-o",
        s(&picture),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(picture.is_file());
}

/// Runs `btr-sim args` in `cwd` with `home` as the home folder (`None`: no HOME).
fn btr_sim_at(args: &[&str], cwd: &Path, home: Option<&Path>) -> std::process::Output {
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_btr-sim"));
    command.args(args).current_dir(cwd);
    match home {
        Some(home) => command.env("HOME", home),
        None => command.env_remove("HOME"),
    };
    command.output().unwrap()
}

/// Every file under `dir`, as paths relative to it, sorted.
fn files_under(dir: &Path) -> Vec<String> {
    let mut found = vec![];
    let mut folders = vec![dir.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
            } else {
                let relative = path.strip_prefix(dir).unwrap();
                found.push(relative.to_string_lossy().into_owned());
            }
        }
    }
    found.sort();
    found
}

#[test]
fn without_an_output_path_pictures_go_to_btr_sim_in_the_home_folder() {
    let dir = tempfile::tempdir().unwrap();
    let (home, cwd) = (dir.path().join("home"), dir.path().join("checkout"));
    std::fs::create_dir_all(&home).unwrap();
    std::fs::create_dir_all(&cwd).unwrap();
    let corridor = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/corridor");
    let (demos, log) = (corridor.join("demos.json"), corridor.join("run-left.csv"));
    for args in [
        &["traces", "--task", "look", "--demos", "1", "--trials", "1"][..],
        &[
            "posterior",
            "--task",
            "look",
            "--demos",
            "1",
            "--trial",
            "2",
        ],
        &[
            "posterior",
            "--demos-file",
            s(&demos),
            "--observations",
            s(&log),
        ],
    ] {
        let out = btr_sim_at(args, &cwd, Some(&home));
        assert!(
            out.status.success(),
            "btr-sim {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert_eq!(
        files_under(&home),
        [
            "btr-sim/posterior-look-trial2.png",
            "btr-sim/posterior-run-left.png",
            "btr-sim/traces-look.png",
        ]
    );
    assert_eq!(
        files_under(&cwd),
        Vec::<String>::new(),
        "written in the current folder"
    );
}

#[test]
fn the_default_folders_are_checked_before_anything_runs() {
    // ~/btr-sim is a file: every command that would write in it stops at once, naming it.
    let home = tempfile::tempdir().unwrap();
    let taken = home.path().join("btr-sim");
    std::fs::write(&taken, "not a folder").unwrap();
    let cwd = tempfile::tempdir().unwrap();
    for args in [
        &["demo"][..],
        &["sweep", "--figure", "5"],
        &["traces", "--task", "look"],
        &["posterior", "--task", "look"],
    ] {
        let out = btr_sim_at(args, cwd.path(), Some(home.path()));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "btr-sim {args:?} succeeded");
        assert!(out.stdout.is_empty(), "btr-sim {args:?} ran: {stderr}");
        assert!(
            stderr.contains(s(&taken)) && stderr.contains("not a folder"),
            "btr-sim {args:?}: {stderr}"
        );
    }
    assert_eq!(files_under(cwd.path()), Vec::<String>::new());
}

#[test]
fn without_home_a_command_needing_its_default_output_says_to_give_one() {
    let cwd = tempfile::tempdir().unwrap();
    for args in [
        &["demo"][..],
        &["sweep", "--figure", "5"],
        &["traces", "--task", "look"],
        &["posterior", "--task", "look"],
    ] {
        let out = btr_sim_at(args, cwd.path(), None);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "btr-sim {args:?} succeeded");
        assert!(out.stdout.is_empty(), "btr-sim {args:?} ran: {stderr}");
        assert!(
            stderr.contains("HOME is not set") && stderr.contains("-o"),
            "btr-sim {args:?}: {stderr}"
        );
    }
    assert_eq!(files_under(cwd.path()), Vec::<String>::new());
}

/// Runs `sim/scripts/evaluate.sh args` in `cwd` with `home` as the home folder.
fn evaluate(args: &[&str], cwd: &Path, home: &Path) -> (bool, String, String) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/evaluate.sh");
    let out = std::process::Command::new("bash")
        .arg(script)
        .args(args)
        .current_dir(cwd)
        .env("HOME", home)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_evaluation_script_writes_where_it_is_told_and_the_committed_results_only_when_asked() {
    let home = tempfile::tempdir().unwrap();
    let cwd = tempfile::tempdir().unwrap();
    let results = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("results")
        .canonicalize()
        .unwrap();
    // by default: ~/btr-sim/results
    let (ok, stdout, stderr) = evaluate(&["--dry-run"], cwd.path(), home.path());
    assert!(ok, "{stderr}");
    let default = home.path().join("btr-sim/results");
    assert!(
        stdout.starts_with(&format!("writing the results to {} (all)", s(&default))),
        "{stdout}"
    );
    // a relative --out is taken from the caller's folder
    let (ok, stdout, stderr) = evaluate(
        &["--out", "mine", "--dry-run", "eval"],
        cwd.path(),
        home.path(),
    );
    assert!(ok, "{stderr}");
    let mine = cwd.path().canonicalize().unwrap().join("mine");
    assert!(
        stdout.starts_with(&format!("writing the results to {} (eval)", s(&mine))),
        "{stdout}"
    );
    // the committed results only with --update-results, which says so
    let (ok, stdout, stderr) =
        evaluate(&["--update-results", "--dry-run"], cwd.path(), home.path());
    assert!(ok, "{stderr}");
    assert!(
        stdout.starts_with(&format!(
            "rewriting the committed results in {}",
            s(&results)
        )),
        "{stdout}"
    );
    assert!(
        stdout.contains("seed 4099; sweep: 100 trials, 20 selections"),
        "{stdout}"
    );
    // mistakes are refused, naming them
    for (args, says) in [
        (
            &["--update-results", "--out", "x"][..],
            "two different places",
        ),
        (&["--out"], "--out needs a folder"),
        (&["--ouput", "x"], "unknown argument '--ouput'"),
        (&["evaluate"], "unknown argument 'evaluate'"),
    ] {
        let (ok, stdout, stderr) = evaluate(args, cwd.path(), home.path());
        assert!(!ok, "evaluate.sh {args:?} succeeded: {stdout}");
        assert!(stderr.contains(says), "evaluate.sh {args:?}: {stderr}");
    }
    assert_eq!(files_under(home.path()), Vec::<String>::new());
    assert_eq!(files_under(cwd.path()), Vec::<String>::new());
}
