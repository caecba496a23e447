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
