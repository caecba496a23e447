//! SPEC §12 conformance: every golden case through the Rust API.

mod common;

use btr::Case;
use common::{assert_close, close, golden_cases};

#[test]
fn every_golden_case_matches_through_step() {
    let cases = golden_cases();
    for path in &cases {
        let case = Case::from_file(path).unwrap();
        assert!(
            !case.observations.is_empty(),
            "{}: no observations",
            path.display()
        );
        assert_eq!(case.observations.len(), case.expected.len());
        let mut replay = case.model.replay().unwrap();
        for (t, (obs, want)) in case.observations.iter().zip(&case.expected).enumerate() {
            let what = format!("{} step {t}", path.file_name().unwrap().to_string_lossy());
            let step = replay.step(obs).unwrap_or_else(|e| panic!("{what}: {e}"));
            assert_close(
                replay.trajectory_probabilities(),
                &want.p_trajectory,
                &format!("{what} p_trajectory"),
            );
            assert_close(&step.command, &want.command, &format!("{what} command"));
            assert!(
                close(step.p_end, want.p_end),
                "{what} p_end: got {}, want {}",
                step.p_end,
                want.p_end
            );
            assert_eq!(step.finished, want.finished, "{what} finished");
        }
    }
    eprintln!("{} golden cases", cases.len());
}

#[test]
fn every_golden_case_matches_stage_by_stage() {
    for path in golden_cases() {
        let case = Case::from_file(&path).unwrap();
        let mut replay = case.model.replay().unwrap();
        let mut command = vec![0.0; replay.motor_count()];
        for (t, (obs, want)) in case.observations.iter().zip(&case.expected).enumerate() {
            let what = format!("{} step {t}", path.display());
            replay.observe(obs).unwrap();
            let last: f64 = (0..replay.demo_count())
                .map(|i| *replay.cells(i).unwrap().last().unwrap())
                .sum();
            let want_last = want.p_last_cell.expect("golden records have p_last_cell");
            assert!(
                close(last, want_last),
                "{what} p_last_cell: got {last}, want {want_last}"
            );
            let status = replay.end_test();
            assert!(close(status.p_end, want.p_end), "{what} p_end");
            assert_eq!(status.finished, want.finished, "{what} finished");
            replay.command_into(&mut command).unwrap();
            assert_close(&command, &want.command, &format!("{what} command"));
            replay.predict();
        }
    }
}

#[test]
fn the_straightforward_transcription_agrees_with_the_golden_cases() {
    // The baseline of `btr-dev bench` is an independent reading of SPEC §4–§7: it must
    // match the same expected records (commands and p_end; p_trajectory before the
    // prediction equals the mass after it).
    for path in golden_cases() {
        let case = Case::from_file(&path).unwrap();
        let mut baseline = btr_testkit::reference::ReferenceReplay::new(&case.model).unwrap();
        for (t, (obs, want)) in case.observations.iter().zip(&case.expected).enumerate() {
            let what = format!("{} step {t}", path.display());
            let (command, p_end) = baseline.step(obs).unwrap();
            assert_close(&command, &want.command, &format!("{what} baseline command"));
            assert!(close(p_end, want.p_end), "{what} baseline p_end");
            assert_close(
                &baseline.trajectory_probabilities(),
                &want.p_trajectory,
                &what,
            );
        }
    }
}
