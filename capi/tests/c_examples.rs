//! The C and C++ examples (`examples_cpp/01_c_minimal`, `02_cpp_replay`) compiled with
//! warnings as errors against `include/btr.h` (and the C++ wrapper) and the cdylib this
//! `cargo test` just built, then run on the corridor example: a header or example that
//! no longer compiles, links or replays fails `cargo test` itself. The compiler is the
//! one the `cc` crate picks for the target (`CC`/`CXX` and `CFLAGS`/`CXXFLAGS` apply).
//! scripts/test-c.sh builds the same examples with CMake against the installed library.

use std::path::PathBuf;
use std::process::Command;

fn repository() -> PathBuf {
    // capi/ is one folder below the repository root.
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("capi/ has a parent")
        .to_path_buf()
}

/// Where this build's artefacts are: the test runs as `<target>/<profile>/deps/c_examples-…`,
/// next to the library's artefacts (`cargo test` leaves them in deps/; `cargo build`
/// copies them up to `<profile>/`).
fn artefact_dirs() -> [PathBuf; 2] {
    let exe = std::env::current_exe().expect("the test executable's path");
    let deps = exe
        .parent()
        .expect("the test executable's folder")
        .to_path_buf();
    let profile = deps.parent().expect("<target>/<profile>").to_path_buf();
    [deps, profile]
}

/// A folder with the just-built cdylib under the names a C program links and loads:
/// libbtr.so for `-lbtr` and its SONAME libbtr.so.0 for the loader.
/// Made once per test run: the tests run in parallel and would race on the links.
fn library_dir() -> PathBuf {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(make_library_dir).clone()
}

fn make_library_dir() -> PathBuf {
    let [deps, profile] = artefact_dirs();
    // The C interface's cdylib (installed as libbtr.so by scripts/install.sh).
    let cdylib = [&deps, &profile]
        .iter()
        .flat_map(|dir| ["libbtr.so", "libbtr_capi.so"].map(|name| dir.join(name)))
        .find(|path| path.exists())
        .unwrap_or_else(|| {
            panic!(
                "no libbtr cdylib in {} or {}",
                deps.display(),
                profile.display()
            )
        });
    let dir = profile.join("c-examples");
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["libbtr.so", "libbtr.so.0"] {
        let link = dir.join(name);
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(&cdylib, &link).unwrap();
    }
    dir
}

/// The target's C (or C++) compiler with cc's base flags for an unoptimised debug build.
fn compiler(cpp: bool) -> Command {
    cc::Build::new()
        .cargo_metadata(false)
        .cpp(cpp)
        .target(env!("BTR_TARGET"))
        .host(env!("BTR_HOST"))
        .opt_level(0)
        .debug(true)
        .get_compiler()
        .to_command()
}

fn run(mut command: Command, what: &str) -> String {
    let line = std::iter::once(command.get_program())
        .chain(command.get_args())
        .map(|part| part.to_string_lossy())
        .collect::<Vec<_>>()
        .join(" ");
    let output = command
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot run {line}: {e}"));
    assert!(
        output.status.success(),
        "{what} failed ({}):\n{line}\n{}{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// Compiles and links one example, runs it on the corridor demo set and its left-hand run,
/// and checks that the replay finished.
fn build_and_replay(example: &str, source: &str, cpp: bool, flags: &[&str]) {
    let root = repository();
    let libs = library_dir();
    let binary = libs.join(example);
    let mut compile = compiler(cpp);
    compile
        .args(flags)
        .args(["-Wall", "-Wextra", "-Wpedantic", "-Werror"])
        .arg("-I")
        .arg(root.join("include"))
        .arg("-I")
        .arg(root.join("bindings/cpp/include"))
        .arg(root.join("examples_cpp").join(example).join(source))
        .arg("-o")
        .arg(&binary)
        .arg(format!("-L{}", libs.display()))
        .arg(format!("-Wl,-rpath,{}", libs.display()))
        .args(["-lbtr", "-lm"]);
    run(compile, &format!("compiling {example}"));

    let corridor = root.join("examples/corridor");
    let mut replay = Command::new(&binary);
    replay
        .arg(corridor.join("demos.json"))
        .arg(corridor.join("run-left.csv"));
    let out = run(replay, &format!("running {example}"));
    assert!(out.contains("step 0"), "{example} printed no step:\n{out}");
    assert!(
        out.contains("finished"),
        "{example}: the replay of run-left.csv did not finish:\n{out}"
    );

    let mut usage = Command::new(&binary);
    let status = usage.output().expect("the example runs").status;
    assert_eq!(status.code(), Some(2), "{example} without arguments");
}

#[test]
fn c_minimal_compiles_without_warnings_and_replays() {
    build_and_replay("01_c_minimal", "main.c", false, &["-std=c11"]);
}

#[test]
fn cpp_replay_compiles_without_warnings_and_replays() {
    build_and_replay("02_cpp_replay", "main.cpp", true, &["-std=c++17"]);
}
