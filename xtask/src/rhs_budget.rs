//! `cargo xtask rhs-budget`: the instructions of one right-hand side at N = 3 and N = 12 under
//! callgrind (deterministic, unlike timings), against the committed figures below; fails when
//! a count grows more than 10 % over its figure. One call's count is the difference of two runs
//! of examples/rhs_loop.rs (release) with 2,000 and 1,000 calls, so start-up cancels. Both builds
//! of the hot loops are held to their figures: the portable one always, the AVX one where the
//! CPU (as valgrind reports it) has AVX. `cargo xtask test` runs it when valgrind is installed,
//! and always in CI (MAGPIPE_DIST=1).

use std::process::Command;

use crate::{cargo, run, target_dir, Result};

/// Committed instructions of one right-hand side: (N, build, instructions), measured with
/// `cargo xtask rhs-budget` (rustc 1.95, the release profile).
const BUDGET: [(usize, &str, u64); 4] = [(3, "rhs", 6_513), (12, "rhs", 64_597), (3, "portable", 11_678), (12, "portable", 115_625)];

/// Largest growth over a committed figure that passes.
const TOLERANCE: f64 = 0.10;

/// Instructions valgrind's callgrind counts for a whole run of the example.
fn instructions(exe: &std::path::Path, n: usize, calls: usize, build: &str) -> Result<u64> {
    let out = Command::new("valgrind")
        .args(["--tool=callgrind", "--callgrind-out-file=/dev/null"])
        .arg(exe)
        .args([n.to_string(), calls.to_string(), build.to_string()])
        .output()
        .map_err(|e| format!("valgrind: {e} (the Debian/Ubuntu package valgrind)"))?;
    let text = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(format!("callgrind on rhs_loop failed:\n{text}"));
    }
    text.lines()
        .find_map(|l| l.split("Collected :").nth(1))
        .and_then(|x| x.trim().parse().ok())
        .ok_or_else(|| format!("no instruction count in callgrind's output:\n{text}"))
}

/// Whether the CPU has AVX (valgrind passes the host's CPUID through for it).
fn has_avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

pub fn run_budget() -> Result<()> {
    run(cargo().args(["build", "--release", "-p", "magpipe", "--example", "rhs_loop"]))?;
    let exe = target_dir().join("release/examples").join(format!("rhs_loop{}", std::env::consts::EXE_SUFFIX));
    let mut failures = Vec::new();
    println!("{:>4} {:>9} {:>12} {:>12} {:>8}", "N", "build", "instructions", "committed", "ratio");
    for (n, build, committed) in BUDGET {
        // Without AVX the default build is the portable one: its own figure holds it.
        let build = if build == "rhs" && !has_avx() { "portable" } else { build };
        let per_call = instructions(&exe, n, 2000, build)?.saturating_sub(instructions(&exe, n, 1000, build)?) / 1000;
        let ratio = per_call as f64 / committed as f64;
        println!("{n:>4} {build:>9} {per_call:>12} {committed:>12} {ratio:>8.3}");
        if ratio > 1.0 + TOLERANCE {
            failures.push(format!("N = {n} ({build}): {per_call} instructions a right-hand side, over {committed} + 10 %"));
        }
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(failures.join("\n"))
    }
}
