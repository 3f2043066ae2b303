//! `cargo xtask fuzz [--seconds S] [--save-corpus] [TARGET]`: the cargo-fuzz targets of fuzz/,
//! each for S seconds (default 60) under AddressSanitizer, from the committed seeds
//! (fuzz/seeds/<target>/) and the working corpus (fuzz/corpus/<target>/, not committed). Crash,
//! timeout and out-of-memory inputs go into the regression corpus fuzz/regressions/<target>/,
//! replayed on stable by tests/fuzz_regressions.rs; `--save-corpus` adds a minimal subset of
//! the working corpus that covers the same edges as well. Needs a nightly toolchain and cargo-fuzz
//! (`rustup toolchain install nightly`, `cargo install cargo-fuzz`); nothing else does.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::{root, run, Result};

pub const TARGETS: [&str; 2] = ["deserialize_state", "call_sequence"];

const USAGE: &str = "usage: cargo xtask fuzz [--seconds S (default 60)] [--save-corpus] [deserialize_state | call_sequence]";

/// `cargo +nightly fuzz ...` in fuzz/'s parent, with the variables of the calling (stable)
/// cargo removed so that the nightly toolchain and fuzz/target are used.
fn cargo_fuzz() -> Command {
    let mut c = Command::new("cargo");
    c.current_dir(root()).args(["+nightly", "fuzz"]);
    for v in ["RUSTUP_TOOLCHAIN", "RUSTC", "RUSTC_WRAPPER", "RUSTFLAGS", "CARGO_TARGET_DIR", "CARGO_BUILD_TARGET"] {
        c.env_remove(v);
    }
    c
}

fn succeeds(cmd: &mut Command) -> bool {
    cmd.output().map(|o| o.status.success()).unwrap_or(false)
}

/// The file names in a directory (empty if it does not exist).
fn names(dir: &Path) -> Vec<String> {
    fs::read_dir(dir).map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect()).unwrap_or_default()
}

/// Copy the files of `from` that `to` does not have; their names.
fn copy_new(from: &Path, to: &Path, only: impl Fn(&str) -> bool) -> Result<Vec<String>> {
    let have = names(to);
    let mut copied = Vec::new();
    for name in names(from).into_iter().filter(|n| only(n) && !have.contains(n)) {
        fs::create_dir_all(to).map_err(|e| format!("cannot create {}: {e}", to.display()))?;
        fs::copy(from.join(&name), to.join(&name)).map_err(|e| format!("cannot copy {name} to {}: {e}", to.display()))?;
        copied.push(name);
    }
    Ok(copied)
}

pub fn run_fuzz(args: &[String]) -> Result<()> {
    let (mut seconds, mut save_corpus, mut targets) = (60u64, false, Vec::new());
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--seconds" => seconds = it.next().and_then(|s| s.parse().ok()).ok_or(USAGE)?,
            "--save-corpus" => save_corpus = true,
            t if TARGETS.contains(&t) => targets.push(t),
            _ => return Err(USAGE.into()),
        }
    }
    if targets.is_empty() {
        targets = TARGETS.to_vec();
    }
    if !succeeds(cargo_fuzz().arg("--version")) {
        let nightly = succeeds(Command::new("cargo").args(["+nightly", "--version"]).env_remove("RUSTUP_TOOLCHAIN"));
        return Err(if nightly {
            "cargo-fuzz is missing: `cargo install cargo-fuzz` (it runs on the nightly toolchain)".into()
        } else {
            "cargo fuzz needs a nightly toolchain: `rustup toolchain install nightly`, then `cargo install cargo-fuzz`".into()
        });
    }
    let fuzz = root().join("fuzz");
    let mut failed = Vec::new();
    for t in targets {
        let corpus: PathBuf = fuzz.join("corpus").join(t);
        fs::create_dir_all(&corpus).map_err(|e| format!("cannot create {}: {e}", corpus.display()))?;
        let regressions = fuzz.join("regressions").join(t);
        println!("xtask: fuzzing {t} for {seconds} s (AddressSanitizer)");
        // The seeds are a second, read-only corpus: new inputs go into the first one.
        let status = run(cargo_fuzz()
            .args(["run", "--sanitizer", "address", t])
            .arg(&corpus)
            .arg(fuzz.join("seeds").join(t))
            .arg("--")
            .arg(format!("-max_total_time={seconds}"))
            .args(["-timeout=60", "-max_len=4096", "-print_final_stats=1"]));
        let found = copy_new(&fuzz.join("artifacts").join(t), &regressions, |n| {
            ["crash-", "timeout-", "oom-", "leak-"].iter().any(|p| n.starts_with(p))
        })?;
        for name in &found {
            println!("xtask: {t}: kept {name} in {}", regressions.display());
        }
        if let Err(e) = status {
            failed.push(format!("{t}: {e}"));
            continue;
        }
        if save_corpus {
            // The smallest set of inputs that reaches every edge the corpus reaches (hit counts
            // ignored: `cargo fuzz cmin` keeps those too, some 6 times as many files).
            let min = fuzz.join("corpus").join(format!("{t}.min"));
            let _ = fs::remove_dir_all(&min);
            fs::create_dir_all(&min).map_err(|e| format!("cannot create {}: {e}", min.display()))?;
            run(cargo_fuzz().args(["run", "--sanitizer", "address", t]).arg(&min).arg(&corpus).args([
                "--",
                "-set_cover_merge=1",
                "-use_counters=0",
                "-max_len=4096",
            ]))?;
            let kept = copy_new(&min, &regressions, |_| true)?;
            println!("xtask: {t}: {} minimised corpus inputs added to {}", kept.len(), regressions.display());
        }
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(format!("the fuzzer found failing inputs (kept in fuzz/regressions/):\n  {}", failed.join("\n  ")))
    }
}
