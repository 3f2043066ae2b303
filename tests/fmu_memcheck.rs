//! Memory: examples/memcheck_cycles.rs (instance life cycles with FMU states through
//! the C functions) natively with 1000 cycles and a constant-VmRSS check, and under valgrind
//! memcheck (20 cycles + one 100-step run: valgrind runs the FMU about 50 times slower) with
//! `--error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect`, when
//! valgrind is installed (.ci/run installs it). `cargo xtask memcheck` runs the release build
//! of the example under valgrind with all 1000 cycles.

use std::path::PathBuf;
use std::process::Command;

/// The example binary cargo built next to this test (target/<profile>/examples/).
fn example() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>/deps/<test>");
    let path = dir.join("examples").join(format!("memcheck_cycles{}", std::env::consts::EXE_SUFFIX));
    assert!(path.exists(), "{} is missing: cargo test builds the examples (run through cargo test)", path.display());
    path
}

#[test]
fn a_thousand_cycles_keep_memory_constant() {
    let out = Command::new(example()).args(["1000", "--rss-bound-kib", "512"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    eprintln!("{text}");
    assert!(out.status.success(), "memcheck_cycles failed: {text}");
}

#[test]
fn valgrind_memcheck_finds_no_errors_and_no_leaks() {
    if Command::new("valgrind").arg("--version").output().is_err() {
        eprintln!("valgrind is not installed: memcheck skipped (.ci/run installs it)");
        return;
    }
    let out = Command::new("valgrind")
        .args(["-q", "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect"])
        .arg(example())
        .arg("20")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    eprintln!("{text}");
    assert!(out.status.success(), "valgrind memcheck reported errors or leaks:\n{text}");
    assert!(!text.contains("definitely lost") && !text.contains("Invalid "), "{text}");
}
