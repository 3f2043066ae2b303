//! `cargo xtask <command>`: the project's build and test tasks, with nothing but cargo, python3,
//! the standard library and the zip crate.
//!
//! - `fmu`   release build, then `target/fmu/MagPipe.fmu` (modelDescription.xml + the library);
//!   `fmu --modes N` builds for N modes (Model Exchange with 2N states) into target/fmu/N<N>/;
//!   `fmu --fmi3` builds the FMI 3.0 FMU target/fmu/MagPipe3.fmu from the same library;
//!   `fmu --physical` the physical-units FMU target/fmu/MagPipePhysical.fmu (with `--fmi3`:
//!   MagPipePhysical3.fmu), the same library again under its own modelIdentifier
//! - `test`  `cargo test --workspace`, the FMUs (MagPipe, MagPipe3, MagPipePhysical, MagPipePhysical3), a pinned
//!   Python venv in `.venv`, pytest on tests/python
//! - `demo`  the FMU, then examples/demo.py through FMPy: out/demo.csv and out/demo_*.png
//! - `bench` `cargo bench --workspace`, the FMI-layer timings of tests/fmu_timing.rs and the same
//!   limit cycle through FMPy (examples/bench_fmpy.py), Model Exchange with CVODE against
//!   co-simulation at equal accuracy (examples/bench_me.py), and the cost against the
//!   communication step on the FMI functions and through FMPy (examples/communication_steps.rs,
//!   examples/bench_communication_fmpy.py; out/communication_steps.png), every output against
//!   the tip alone and each analysis output's cost (examples/bench_every_output.py,
//!   examples/analysis_cost.rs)
//! - `rhs-budget` the instructions of one right-hand side at N = 3 and 12 under callgrind
//!   against committed figures (xtask/src/rhs_budget.rs; part of `test` where valgrind is)
//! - `memcheck` valgrind memcheck over the release build of examples/memcheck_cycles.rs (1000
//!   instance life cycles with FMU states, then a 100-step run): no errors, no leaks
//! - `linearise` the state-space model about an equilibrium as JSON (xtask/src/linearise.rs);
//!   `linearise --physical` in MagPipePhysical.fmu's units (the pipe's properties, U in m/s)
//! - `figures` the paper's figures through the FMU into docs/figures/ (xtask/src/figures.rs)
//! - `fuzz` the cargo-fuzz targets of fuzz/, 60 s each under ASan (nightly + cargo-fuzz;
//!   xtask/src/fuzz.rs)
//! - `dist` `target/dist/MagPipe.fmu` for distribution: stripped release builds for Linux x86-64
//!   (glibc 2.17), Windows x86-64 and Linux AArch64, documentation and licences, then its checks
//!   (exports, glibc version, size, the default scene under wine and qemu; xtask/src/dist.rs);
//!   MagPipe3.fmu, MagPipePhysical.fmu and MagPipePhysical3.fmu beside it, the same binaries

mod dist;
mod figures;
mod fuzz;
mod linearise;
mod rhs_budget;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

/// Pinned Python packages (one `name==version` a line).
const REQUIREMENTS: &str = "tests/python/requirements.txt";

type Result<T> = std::result::Result<T, String>;

#[path = "../../modelDescription/variables.rs"]
#[allow(dead_code)]
mod variables;

#[path = "../../modelDescription/fmi2.rs"]
#[allow(dead_code)]
mod fmi2;

#[path = "../../modelDescription/fmi3.rs"]
#[allow(dead_code)]
mod fmi3;

use variables::Variant;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("fmu") => fmu_options(&args[1..])
            .and_then(|(modes, version, variant)| fmu_of(variant, modes, version))
            .map(|p| println!("xtask: wrote {}", p.display())),
        Some("test") => test(&args[1..]),
        Some("demo") => demo(&args[1..]),
        Some("bench") => bench(),
        Some("memcheck") => memcheck(&args[1..]),
        Some("rhs-budget") => rhs_budget::run_budget(),
        Some("linearise") => linearise::run(&args[1..]),
        Some("figures") => figures::run(&args[1..]),
        Some("fuzz") => fuzz::run_fuzz(&args[1..]),
        Some("dist") => dist::run_dist(&args[1..]),
        _ => {
            Err("usage: cargo xtask <fmu [--modes N] [--fmi3] [--physical] | test [pytest args] | rhs-budget | memcheck [CYCLES] | demo [demo.py args] | bench | linearise [--physical] ARGS | figures [figures.py args] | fuzz [--seconds S] [--save-corpus] [TARGET] | dist>"
                .into())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The workspace root (the parent of xtask/).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace").to_path_buf()
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .map(|p| if p.is_absolute() { p } else { root().join(p) })
        .unwrap_or_else(|| root().join("target"))
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    c.current_dir(root());
    c
}

fn run(cmd: &mut Command) -> Result<()> {
    let status = cmd.status().map_err(|e| format!("cannot run {cmd:?}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{cmd:?} failed with {status}"))
    }
}

/// The FMI version of an FMU: 2.0 (`MagPipe.fmu`) or 3.0 (`MagPipe3.fmu`); one library
/// exports the functions of both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Version {
    Fmi2,
    Fmi3,
}

/// The host's binaries/<platform> folder for `version`, cargo's output name and the library's
/// name in the FMU (the modelIdentifier of `variant`).
fn platform(version: Version, variant: Variant) -> Result<(&'static str, &'static str, String)> {
    let fmi3 = version == Version::Fmi3;
    let id = if fmi3 { variant.model_identifier_fmi3() } else { variant.model_identifier() };
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok((if fmi3 { "x86_64-linux" } else { "linux64" }, "libmagpipe.so", format!("{id}.so"))),
        ("linux", "aarch64") if fmi3 => Ok(("aarch64-linux", "libmagpipe.so", format!("{id}.so"))),
        ("macos", arch @ ("x86_64" | "aarch64")) => Ok((
            if !fmi3 {
                "darwin64"
            } else if arch == "x86_64" {
                "x86_64-darwin"
            } else {
                "aarch64-darwin"
            },
            "libmagpipe.dylib",
            format!("{id}.dylib"),
        )),
        ("windows", "x86_64") => Ok((if fmi3 { "x86_64-windows" } else { "win64" }, "magpipe.dll", format!("{id}.dll"))),
        (os, arch) => Err(format!("no {version:?} platform name for {os}/{arch}")),
    }
}

/// `[--modes N] [--fmi3] [--physical]` of `cargo xtask fmu` (default N = 3, FMI 2.0, MagPipe).
fn fmu_options(args: &[String]) -> Result<(usize, Version, Variant)> {
    let (mut modes, mut version, mut variant) = (variables::DEFAULT_MODES, Version::Fmi2, Variant::Regular);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--fmi3" => version = Version::Fmi3,
            "--physical" => variant = Variant::Physical,
            "--modes" => {
                let n = it.next().ok_or("--modes needs a number")?;
                modes = n.parse().map_err(|e| format!("--modes {n}: {e}"))?;
            }
            _ => return Err("usage: cargo xtask fmu [--modes N] [--fmi3] [--physical]".into()),
        }
    }
    Ok((modes, version, variant))
}

/// The default FMU (N = 3): target/fmu/MagPipe.fmu.
fn fmu() -> Result<PathBuf> {
    fmu_for(variables::DEFAULT_MODES, Version::Fmi2)
}

/// MagPipe for N modes and an FMI version ([`fmu_of`]).
fn fmu_for(modes: usize, version: Version) -> Result<PathBuf> {
    fmu_of(Variant::Regular, modes, version)
}

/// Release build of the library for N modes (MAGPIPE_MODES; Model Exchange has 2N states),
/// zipped with the model description of `variant` emitted for N (modelDescription/fmi2.rs or
/// fmi3.rs): target/fmu/MagPipe.fmu (MagPipe3.fmu for FMI 3.0; MagPipePhysical.fmu and
/// MagPipePhysical3.fmu for the physical variant) for the default N = 3, target/fmu/N<N>/ otherwise.
fn fmu_of(variant: Variant, modes: usize, version: Version) -> Result<PathBuf> {
    let mut build = cargo();
    build.args(["build", "--release", "-p", "magpipe", "--lib"]);
    if modes == variables::DEFAULT_MODES {
        build.env_remove("MAGPIPE_MODES");
    } else {
        build.env("MAGPIPE_MODES", modes.to_string());
    }
    let (xml_text, id) = match version {
        Version::Fmi2 => (fmi2::model_description_of(variant, modes)?, variant.model_identifier()),
        Version::Fmi3 => (fmi3::model_description_of(variant, modes)?, variant.model_identifier_fmi3()),
    };
    let file_name = format!("{id}.fmu");
    let file_name = file_name.as_str();
    run(&mut build)?;
    let (plat, built, name) = platform(version, variant)?;
    let lib = target_dir().join("release").join(built);
    let out_dir =
        if modes == variables::DEFAULT_MODES { target_dir().join("fmu") } else { target_dir().join("fmu").join(format!("N{modes}")) };
    fs::create_dir_all(&out_dir).map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let out = out_dir.join(file_name);
    let read = |p: &Path| fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display()));
    let (lib_bytes, xml_bytes) = (read(&lib)?, xml_text.into_bytes());
    let tmp = out_dir.join(format!("{file_name}.part"));
    let file = fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let zerr = |e: zip::result::ZipError| format!("writing {}: {e}", out.display());
    let ioerr = |e: std::io::Error| format!("writing {}: {e}", out.display());
    zip.start_file("modelDescription.xml", options.unix_permissions(0o644)).map_err(zerr)?;
    zip.write_all(&xml_bytes).map_err(ioerr)?;
    zip.add_directory("binaries/", options.unix_permissions(0o755)).map_err(zerr)?;
    zip.add_directory(format!("binaries/{plat}/"), options.unix_permissions(0o755)).map_err(zerr)?;
    zip.start_file(format!("binaries/{plat}/{name}"), options.unix_permissions(0o755)).map_err(zerr)?;
    zip.write_all(&lib_bytes).map_err(ioerr)?;
    zip.finish().map_err(zerr)?;
    fs::rename(&tmp, &out).map_err(|e| format!("cannot move {} to {}: {e}", tmp.display(), out.display()))?;
    Ok(out)
}

/// The venv's Python with the pinned requirements installed (created or updated if needed).
fn venv() -> Result<PathBuf> {
    let dir = root().join(".venv");
    let python = if cfg!(windows) { dir.join("Scripts/python.exe") } else { dir.join("bin/python") };
    let wanted = fs::read_to_string(root().join(REQUIREMENTS)).map_err(|e| format!("cannot read {REQUIREMENTS}: {e}"))?;
    let stamp = dir.join("magpipe-requirements.txt");
    if python.exists() && fs::read_to_string(&stamp).is_ok_and(|s| s == wanted) {
        return Ok(python);
    }
    if !python.exists() {
        let py = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        println!("xtask: creating {} with {py}", dir.display());
        run(Command::new(&py).arg("-m").arg("venv").arg(&dir))
            .map_err(|e| format!("{e}\n(on Debian/Ubuntu the venv module is in the package python3-venv)"))?;
    }
    println!("xtask: installing the pinned Python packages of {REQUIREMENTS}");
    run(Command::new(&python).args(["-m", "pip", "install", "--disable-pip-version-check", "-q", "-r"]).arg(root().join(REQUIREMENTS)))?;
    fs::write(&stamp, wanted).map_err(|e| format!("cannot write {}: {e}", stamp.display()))?;
    Ok(python)
}

fn test(pytest_args: &[String]) -> Result<()> {
    run(cargo().args(["test", "--workspace"]))?;
    // The trackers against fresh instances at strong fields (|P| up to 100, 1,284 points, about
    // 11 min on one core): always in CI, elsewhere with MAGPIPE_LONG_TESTS=1.
    let on = |name: &str| std::env::var_os(name).is_some_and(|v| v == "1");
    if on("MAGPIPE_DIST") || on("MAGPIPE_LONG_TESTS") {
        run(cargo().args(["test", "-p", "magpipe", "--test", "analysis_tracking", "--", "--ignored"]))?;
    } else {
        println!("xtask: the strong-field comparison of the trackers is skipped (11 min; MAGPIPE_LONG_TESTS=1 runs it, CI always does)");
    }
    // The right-hand side's instruction budget (callgrind): where valgrind is, and always in CI.
    if Command::new("valgrind").arg("--version").output().is_ok() || std::env::var_os("MAGPIPE_DIST").is_some_and(|v| v == "1") {
        rhs_budget::run_budget()?;
    } else {
        println!("xtask: valgrind is not installed: the right-hand side's instruction budget is skipped (.ci/run installs it)");
    }
    let fmu = fmu()?;
    let fmu3 = fmu_for(variables::DEFAULT_MODES, Version::Fmi3)?;
    let physical = fmu_of(Variant::Physical, variables::DEFAULT_MODES, Version::Fmi2)?;
    let physical3 = fmu_of(Variant::Physical, variables::DEFAULT_MODES, Version::Fmi3)?;
    // The distribution FMU and its checks (SKIPPED, with what is missing, where tools lack).
    let dist = dist::for_test()?;
    let python = venv()?;
    let mut cmd = Command::new(python);
    cmd.current_dir(root())
        .args(["-m", "pytest", "tests/python", "-q", "-rs", "-p", "no:cacheprovider"])
        .args(pytest_args)
        .env("MAGPIPE_FMU", &fmu)
        .env("MAGPIPE_FMU3", &fmu3)
        .env("MAGPIPE_PHYSICAL_FMU", &physical)
        .env("MAGPIPE_PHYSICAL_FMU3", &physical3)
        // Built by tests/fmusim/build.sh (.ci/run); test_fmusim.py skips without it outside CI.
        .env("MAGPIPE_FMUSIM", target_dir().join("fmusim").join("fmusim"));
    match dist {
        Ok(path) => cmd.env("MAGPIPE_DIST_FMU", path).env_remove("MAGPIPE_DIST_SKIPPED"),
        Err(why) => cmd.env("MAGPIPE_DIST_SKIPPED", why).env_remove("MAGPIPE_DIST_FMU"),
    };
    run(&mut cmd)
}

/// valgrind memcheck over examples/memcheck_cycles.rs (release): exit code 1 on any error or a
/// definite or indirect leak.
fn memcheck(args: &[String]) -> Result<()> {
    let cycles = match args {
        [] => "1000".to_string(),
        [n] if n.parse::<usize>().is_ok() => n.clone(),
        _ => return Err("usage: cargo xtask memcheck [CYCLES (default 1000)]".into()),
    };
    run(cargo().args(["build", "--release", "-p", "magpipe", "--example", "memcheck_cycles"]))?;
    let exe = target_dir().join("release/examples").join(format!("memcheck_cycles{}", std::env::consts::EXE_SUFFIX));
    run(Command::new("valgrind")
        .args(["--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect"])
        .arg(&exe)
        .arg(&cycles))
    .map_err(|e| format!("{e}\n(valgrind is in the Debian/Ubuntu package valgrind)"))
}

fn demo(args: &[String]) -> Result<()> {
    let fmu = fmu()?;
    let python = venv()?;
    let mut cmd = Command::new(python);
    cmd.current_dir(root()).arg("examples/demo.py").arg("--fmu").arg(&fmu).args(args);
    run(&mut cmd)
}

fn bench() -> Result<()> {
    run(cargo().args(["bench", "--workspace"]))?;
    run(cargo().args([
        "test",
        "--release",
        "-p",
        "magpipe",
        "--test",
        "fmu_timing",
        "--",
        "--ignored",
        "--nocapture",
        "--test-threads=1",
        "fmi_layer_cost",
        "limit_cycle_100_tau",
    ]))?;
    let fmu = fmu()?;
    let python = venv()?;
    run(Command::new(&python).current_dir(root()).arg("examples/bench_fmpy.py").arg("--fmu").arg(&fmu))?;
    // Cost against the communication step: on the FMI functions, then through FMPy (chart).
    let json = root().join("out").join("communication_steps.json");
    run(cargo().args(["run", "--release", "--example", "communication_steps", "--", "--json"]).arg(&json))?;
    run(Command::new(&python)
        .current_dir(root())
        .arg("examples/bench_communication_fmpy.py")
        .arg("--fmu")
        .arg(&fmu)
        .arg("--rust")
        .arg(&json)
        .arg("--out")
        .arg(root().join("out").join("communication_steps.png")))?;
    // Every output against the tip alone (the analysis trackers), per-output costs, the Fig. 5
    // sweep by the tracker against fresh instances; the trackers' own cost per point.
    run(Command::new(&python)
        .current_dir(root())
        .arg("examples/bench_every_output.py")
        .arg("--fmu")
        .arg(&fmu)
        .arg("--png")
        .arg(root().join("out").join("critical_velocity_tracked.png")))?;
    run(cargo().args(["run", "--release", "--example", "analysis_cost"]))?;
    run(cargo().args(["run", "--release", "--example", "analysis_cost", "--", "10"]))?;
    // Model Exchange (FMPy + CVODE) against the co-simulation integrator at equal accuracy.
    run(Command::new(&python).current_dir(root()).arg("examples/bench_me.py").arg("--fmu").arg(&fmu))?;
    // model = auto on the mixed scene of docs/model_auto.md (held inputs, then with input derivatives)
    // against the exact model and the hand-picked sequences of rungs; the chart
    // docs/model_auto.png from the first.
    run(cargo().args(["run", "--release", "--example", "mixed_scene"]))?;
    run(cargo().args(["run", "--release", "--example", "mixed_scene", "--", "--derivatives"]))?;
    run(Command::new(&python).current_dir(root()).arg("examples/plot_model_auto.py").arg("out/mixed_scene.csv").arg("docs/model_auto.png"))
}
