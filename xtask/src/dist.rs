//! `cargo xtask dist`: `target/dist/MagPipe.fmu` for distribution, and the checks of it; beside
//! it `MagPipe3.fmu` (FMI 3.0), `MagPipePhysical.fmu` and `MagPipePhysical3.fmu` (the pipe in SI
//! units), the same libraries under each FMU's modelIdentifier.
//!
//! The FMU holds the model description for the default N, a release build of the library for
//! three platforms, built into `target/dist-build` (so the normal release build stays as it is)
//! with symbols stripped and no debug information:
//!
//! | folder | rustc target | linker |
//! |---|---|---|
//! | `binaries/linux64/MagPipe.so` | x86_64-unknown-linux-gnu | zig through cargo-zigbuild, against glibc 2.17 |
//! | `binaries/win64/MagPipe.dll` | x86_64-pc-windows-gnu | Debian's mingw-w64 (`x86_64-w64-mingw32-gcc`) |
//! | `binaries/aarch64-linux/MagPipe.so` | aarch64-unknown-linux-gnu | zig, against glibc 2.17 |
//!
//! and `documentation/` (index.html from `dist/documentation/index.html.in` with the variable
//! tables generated from the model description, and the licences). cargo-zigbuild and zig are
//! pinned in `dist/requirements.txt` and installed from PyPI into the venv `target/dist-tools`.
//!
//! Then the checks, each printed as PASS, FAIL or SKIPPED (with the reason): the exported symbols
//! (exactly the 44 FMI 2.0 and the 75 FMI 3.0 functions: the library serves both FMUs), the newest glibc symbol version, the libraries the
//! binaries need, stripping and size, and the default scene run through the FMI functions of each
//! binary by the small driver of `dist/driver` (built for each platform): natively, under wine
//! (with the `ProcessPrng` stand-in of `dist/wine/`) and under qemu-user, for MagPipe.fmu and for
//! MagPipePhysical.fmu (its default pipe, U in m/s). Their tip traces are compared with the
//! native one of the same FMU; every FMU holds the checked libraries byte for byte. `MAGPIPE_DIST=1` turns a skipped check into a failure (CI);
//! `MAGPIPE_DIST=0` makes `cargo xtask test` skip the distribution build.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use std::io::Write as _;

use crate::variables::Variant;
use crate::{cargo, fmi2, fmi3, root, run, target_dir, variables, Result};

/// The 44 functions of FMI 2.0 (common, Model Exchange, co-simulation): each binary exports these
/// and those of FMI 3.0, and nothing else.
pub const FMI2_FUNCTIONS: [&str; 44] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// The 75 functions of FMI 3.0 (common, Model Exchange, co-simulation, scheduled execution): the
/// same library serves MagPipe3.fmu (`cargo xtask fmu --fmi3`), so it exports these too.
pub const FMI3_FUNCTIONS: [&str; 75] = [
    "fmi3GetVersion",
    "fmi3SetDebugLogging",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterEventMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt8",
    "fmi3GetUInt8",
    "fmi3GetInt16",
    "fmi3GetUInt16",
    "fmi3GetInt32",
    "fmi3GetUInt32",
    "fmi3GetInt64",
    "fmi3GetUInt64",
    "fmi3GetBoolean",
    "fmi3GetString",
    "fmi3GetBinary",
    "fmi3GetClock",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt8",
    "fmi3SetUInt8",
    "fmi3SetInt16",
    "fmi3SetUInt16",
    "fmi3SetInt32",
    "fmi3SetUInt32",
    "fmi3SetInt64",
    "fmi3SetUInt64",
    "fmi3SetBoolean",
    "fmi3SetString",
    "fmi3SetBinary",
    "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives",
    "fmi3DoStep",
    "fmi3ActivateModelPartition",
];

/// The glibc the Linux binaries are linked against (cargo-zigbuild's `<target>.2.17`); no symbol
/// version they need may be newer.
const GLIBC_BASELINE: (u32, u32) = (2, 17);

/// Each binary is smaller than this (3 MB): stripped, the library that serves MagPipe,
/// MagPipe3, MagPipePhysical and MagPipePhysical3 measured 2.07 MB (linux64), 2.72 MB (win64) and
/// 1.45 MB (aarch64-linux), the right-hand side's kernels built for AVX and portably included; the
/// bound catches debug info or a stray dependency.
const MAX_LIBRARY_BYTES: u64 = 3_000_000;

/// Shared libraries a Linux binary may need: glibc's and libgcc's, on every Linux with glibc.
const LINUX_NEEDED: [&str; 8] = [
    "libc.so.6",
    "libm.so.6",
    "libpthread.so.0",
    "libdl.so.2",
    "librt.so.1",
    "libgcc_s.so.1",
    "ld-linux-x86-64.so.2",
    "ld-linux-aarch64.so.1",
];

/// DLLs the Windows binary may import: parts of every Windows 10 (compared case-insensitively);
/// a mingw runtime DLL (libgcc_s_seh-1.dll, libwinpthread-1.dll) would not be there.
const WINDOWS_SYSTEM_DLLS: [&str; 10] = [
    "kernel32.dll",
    "ntdll.dll",
    "msvcrt.dll",
    "bcryptprimitives.dll",
    "api-ms-win-core-synch-l1-2-0.dll",
    "userenv.dll",
    "ws2_32.dll",
    "advapi32.dll",
    "bcrypt.dll",
    "shell32.dll",
];

/// Largest difference allowed between a platform's tip trace and the native one (eta1 and zeta1
/// are fractions of L).
const TRACE_TOLERANCE: f64 = 1e-9;

/// Past the flutter onset of the ramp scene the traces of different maths libraries part (see
/// `compare_ramp`); the extremes of eta1 over the last 5 s must still agree to this.
const FLUTTER_EXTREMES_TOLERANCE: f64 = 0.01;

/// Pinned PyPI packages of the build tools (cargo-zigbuild, ziglang).
const TOOLS_REQUIREMENTS: &str = "dist/requirements.txt";

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Run {
    Native,
    Wine,
    Qemu,
}

struct Platform {
    /// binaries/<folder>
    folder: &'static str,
    triple: &'static str,
    /// Linked by zig against glibc 2.17 (else by mingw-w64)
    zig: bool,
    /// cargo's output file name
    built: &'static str,
    /// name in the FMU
    name: &'static str,
    run: Run,
    what: &'static str,
}

const PLATFORMS: [Platform; 3] = [
    Platform {
        folder: "linux64",
        triple: "x86_64-unknown-linux-gnu",
        zig: true,
        built: "libmagpipe.so",
        name: "MagPipe.so",
        run: Run::Native,
        what: "Linux x86-64, glibc 2.17 or newer",
    },
    Platform {
        folder: "win64",
        triple: "x86_64-pc-windows-gnu",
        zig: false,
        built: "magpipe.dll",
        name: "MagPipe.dll",
        run: Run::Wine,
        what: "Windows x86-64 (Windows 10 or newer)",
    },
    Platform {
        folder: "aarch64-linux",
        triple: "aarch64-unknown-linux-gnu",
        zig: true,
        built: "libmagpipe.so",
        name: "MagPipe.so",
        run: Run::Qemu,
        what: "Linux AArch64 (ARM64), glibc 2.17 or newer",
    },
];

/// Where qemu-aarch64 finds the AArch64 glibc (Debian's libc6-arm64-cross).
const AARCH64_SYSROOT: &str = "/usr/aarch64-linux-gnu";

/// `MAGPIPE_DIST`: unset (build and check where the tools are there), `0` (skip), `1` (require:
/// a skipped check fails).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Auto,
    Skip,
    Require,
}

fn mode() -> Result<Mode> {
    match std::env::var("MAGPIPE_DIST").as_deref() {
        Err(_) | Ok("") => Ok(Mode::Auto),
        Ok("0") => Ok(Mode::Skip),
        Ok("1") => Ok(Mode::Require),
        Ok(other) => Err(format!("MAGPIPE_DIST={other}: 0 (skip), 1 (require) or unset")),
    }
}

/// What one check found.
enum Outcome {
    Pass(String),
    Fail(String),
    Skip(String),
}

#[derive(Default)]
struct Report {
    checks: Vec<(String, Outcome)>,
}

impl Report {
    fn add(&mut self, name: impl Into<String>, outcome: Outcome) {
        let name = name.into();
        let (tag, text) = match &outcome {
            Outcome::Pass(t) => ("PASS", t),
            Outcome::Fail(t) => ("FAIL", t),
            Outcome::Skip(t) => ("SKIPPED", t),
        };
        println!("dist: {tag:7} {name}: {text}");
        self.checks.push((name, outcome));
    }

    /// A check that holds if `ok`.
    fn check(&mut self, name: impl Into<String>, ok: bool, text: String) {
        self.add(name, if ok { Outcome::Pass(text) } else { Outcome::Fail(text) });
    }

    /// The closing line, and Err if a check failed (or was skipped under MAGPIPE_DIST=1).
    fn finish(&self, mode: Mode) -> Result<()> {
        let count = |f: fn(&Outcome) -> bool| self.checks.iter().filter(|(_, o)| f(o)).count();
        let passed = count(|o| matches!(o, Outcome::Pass(_)));
        let failed = count(|o| matches!(o, Outcome::Fail(_)));
        let skipped = count(|o| matches!(o, Outcome::Skip(_)));
        println!("dist: {passed} passed, {failed} failed, {skipped} skipped");
        let names =
            |f: fn(&Outcome) -> bool| self.checks.iter().filter(|(_, o)| f(o)).map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ");
        if failed > 0 {
            Err(format!("dist: failed: {}", names(|o| matches!(o, Outcome::Fail(_)))))
        } else if skipped > 0 && mode == Mode::Require {
            Err(format!("dist: skipped under MAGPIPE_DIST=1: {}", names(|o| matches!(o, Outcome::Skip(_)))))
        } else {
            Ok(())
        }
    }
}

/// The executable `name` on PATH.
fn which(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join(name)).find(|p| p.is_file())
}

/// Whether the Rust standard library for `triple` is installed (rustup target add).
fn rust_target_installed(triple: &str) -> bool {
    let Ok(out) = Command::new(std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into())).args(["--print", "sysroot"]).output() else {
        return false;
    };
    let sysroot = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    sysroot.join("lib/rustlib").join(triple).join("lib").is_dir()
}

/// What the build needs and is missing (each with where to get it).
fn missing_build_tools() -> Vec<String> {
    let mut missing = Vec::new();
    if (std::env::consts::OS, std::env::consts::ARCH) != ("linux", "x86_64") {
        missing.push(format!("an x86_64 Linux host (this is {}/{})", std::env::consts::OS, std::env::consts::ARCH));
        return missing;
    }
    for p in &PLATFORMS {
        if !rust_target_installed(p.triple) {
            missing.push(format!("the Rust target {0} (rustup target add {0})", p.triple));
        }
    }
    if which("x86_64-w64-mingw32-gcc").is_none() {
        missing.push("x86_64-w64-mingw32-gcc (Debian package gcc-mingw-w64-x86-64)".into());
    }
    for tool in ["nm", "objdump", "readelf"] {
        if which(tool).is_none() {
            missing.push(format!("{tool} (Debian package binutils)"));
        }
    }
    missing
}

/// What running `run` needs and is missing.
fn missing_run_tools(run: Run) -> Vec<String> {
    match run {
        Run::Native => Vec::new(),
        Run::Wine => {
            ["wine", "wineserver"].iter().filter(|t| which(t).is_none()).map(|t| format!("{t} (Debian packages wine, wine64)")).collect()
        }
        Run::Qemu => {
            let mut m = Vec::new();
            if which("qemu-aarch64").is_none() {
                m.push("qemu-aarch64 (Debian package qemu-user)".to_string());
            }
            if !Path::new(AARCH64_SYSROOT).join("lib/ld-linux-aarch64.so.1").is_file() {
                m.push(format!("the AArch64 glibc in {AARCH64_SYSROOT} (Debian package libc6-arm64-cross)"));
            }
            m
        }
    }
}

/// The venv `target/dist-tools` with cargo-zigbuild and zig from `dist/requirements.txt`
/// (created or updated if needed); returns its bin directory.
fn zig_tools() -> Result<PathBuf> {
    let dir = target_dir().join("dist-tools");
    let bin = dir.join("bin");
    let wanted = fs::read_to_string(root().join(TOOLS_REQUIREMENTS)).map_err(|e| format!("cannot read {TOOLS_REQUIREMENTS}: {e}"))?;
    let stamp = dir.join("magpipe-requirements.txt");
    if bin.join("cargo-zigbuild").is_file() && fs::read_to_string(&stamp).is_ok_and(|s| s == wanted) {
        return Ok(bin);
    }
    if !bin.join("python").exists() {
        let py = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        println!("xtask: creating {} with {py}", dir.display());
        run(Command::new(&py).arg("-m").arg("venv").arg(&dir))
            .map_err(|e| format!("{e}\n(on Debian/Ubuntu the venv module is in the package python3-venv)"))?;
    }
    println!("xtask: installing cargo-zigbuild and zig ({TOOLS_REQUIREMENTS}) into {}", dir.display());
    run(Command::new(bin.join("python"))
        .args(["-m", "pip", "install", "--disable-pip-version-check", "-q", "-r"])
        .arg(root().join(TOOLS_REQUIREMENTS)))?;
    fs::write(&stamp, wanted).map_err(|e| format!("cannot write {}: {e}", stamp.display()))?;
    Ok(bin)
}

fn dist_build_dir() -> PathBuf {
    target_dir().join("dist-build")
}

/// A cargo command with the tools venv first on PATH (cargo finds `cargo-zigbuild` there, and
/// cargo-zigbuild runs zig as `python3 -m ziglang`).
fn cargo_with_tools(tools: &Path) -> Command {
    let mut c = cargo();
    let path = std::env::var_os("PATH").unwrap_or_default();
    let mut dirs = vec![tools.to_path_buf()];
    dirs.extend(std::env::split_paths(&path));
    c.env("PATH", std::env::join_paths(dirs).expect("PATH entries without separators"));
    c
}

/// The release build of the library for the three platforms (stripped, no debug information).
fn build_libraries(tools: &Path) -> Result<()> {
    let release = |c: &mut Command| {
        c.env_remove("MAGPIPE_MODES").env("CARGO_PROFILE_RELEASE_STRIP", "symbols").env("CARGO_PROFILE_RELEASE_DEBUG", "0");
    };
    let mut zig = cargo_with_tools(tools);
    zig.args(["zigbuild", "--release", "-p", "magpipe", "--lib", "--target-dir"]).arg(dist_build_dir());
    for p in PLATFORMS.iter().filter(|p| p.zig) {
        zig.arg("--target").arg(format!("{}.{}.{}", p.triple, GLIBC_BASELINE.0, GLIBC_BASELINE.1));
    }
    release(&mut zig);
    run(&mut zig)?;
    for p in PLATFORMS.iter().filter(|p| !p.zig) {
        let mut c = cargo();
        c.args(["build", "--release", "-p", "magpipe", "--lib", "--target", p.triple, "--target-dir"]).arg(dist_build_dir());
        c.env(format!("CARGO_TARGET_{}_LINKER", p.triple.to_uppercase().replace('-', "_")), "x86_64-w64-mingw32-gcc");
        release(&mut c);
        run(&mut c)?;
    }
    Ok(())
}

fn library_path(p: &Platform) -> PathBuf {
    dist_build_dir().join(p.triple).join("release").join(p.built)
}

/// The FMUs of the distribution: MagPipe and MagPipePhysical, each for FMI 2.0 and 3.0 (one
/// library serves them all).
const FMUS: [(Variant, bool); 4] =
    [(Variant::Regular, false), (Variant::Regular, true), (Variant::Physical, false), (Variant::Physical, true)];

/// The modelIdentifier of a distribution FMU (its file is `<id>.fmu`, its libraries `<id>.so`).
fn identifier(variant: Variant, fmi3: bool) -> &'static str {
    if fmi3 {
        variant.model_identifier_fmi3()
    } else {
        variant.model_identifier()
    }
}

/// `target/dist/<id>.fmu` of a distribution FMU.
fn dist_fmu(variant: Variant, fmi3: bool) -> PathBuf {
    target_dir().join("dist").join(format!("{}.fmu", identifier(variant, fmi3)))
}

/// The binaries/ folder and library name of a platform in the FMU of `variant` (FMI 2.0 or 3.0).
fn library_entry(p: &Platform, variant: Variant, fmi3: bool) -> (String, String) {
    let id = identifier(variant, fmi3);
    if fmi3 {
        fmi3_names(p, id)
    } else {
        (p.folder.to_string(), p.name.replace("MagPipe", id))
    }
}

/// `target/dist/MagPipe.fmu` from the built libraries, and beside it the FMI 3.0
/// `target/dist/MagPipe3.fmu` with the same binaries (the library exports both ABIs) in the
/// FMI 3.0 platform folders, and MagPipePhysical.fmu and MagPipePhysical3.fmu with them too,
/// each library named by its FMU's modelIdentifier.
fn assemble() -> Result<PathBuf> {
    let read = |p: &Path| fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display()));
    for (variant, fmi3) in FMUS {
        let modes = variables::DEFAULT_MODES;
        let xml = if fmi3 { fmi3::model_description_of(variant, modes)? } else { fmi2::model_description_of(variant, modes)? };
        let mut entries = vec![Entry::file("modelDescription.xml", xml.clone().into_bytes(), 0o644), Entry::dir("binaries/")];
        for p in &PLATFORMS {
            let (folder, name) = library_entry(p, variant, fmi3);
            entries.push(Entry::dir(&format!("binaries/{folder}/")));
            entries.push(Entry::file(&format!("binaries/{folder}/{name}"), read(&library_path(p))?, 0o755));
        }
        entries.push(Entry::dir("documentation/"));
        entries.push(Entry::file(
            "documentation/index.html",
            documentation_index(&fmi2::model_description_of(variant, modes)?, variant)?.into_bytes(),
            0o644,
        ));
        entries.push(Entry::dir("documentation/licenses/"));
        licence_entries(&mut entries)?;
        write_fmu(&dist_fmu(variant, fmi3), &entries)?;
    }
    Ok(dist_fmu(Variant::Regular, false))
}

/// The FMI 3.0 platform folder (`<arch>-<os>`) and library name of a platform in the FMU `id`.
fn fmi3_names(p: &Platform, id: &str) -> (String, String) {
    let arch = p.triple.split('-').next().unwrap_or("x86_64");
    let os = if p.triple.contains("windows") { "windows" } else { "linux" };
    (format!("{arch}-{os}"), p.name.replace("MagPipe", id))
}

/// One member of an FMU archive: a directory (no contents) or a file with its Unix mode.
struct Entry {
    name: String,
    contents: Option<Vec<u8>>,
    mode: u32,
}

impl Entry {
    fn file(name: &str, contents: Vec<u8>, mode: u32) -> Self {
        Entry { name: name.into(), contents: Some(contents), mode }
    }

    fn dir(name: &str) -> Self {
        Entry { name: name.into(), contents: None, mode: 0o755 }
    }
}

/// Writes the zip archive `out` (deflated), through a temporary file renamed into place.
fn write_fmu(out: &Path, entries: &[Entry]) -> Result<()> {
    let dir = out.parent().expect("an FMU path has a directory");
    fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let tmp = out.with_extension("fmu.part");
    let file = fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let zerr = |e: zip::result::ZipError| format!("writing {}: {e}", out.display());
    let ioerr = |e: std::io::Error| format!("writing {}: {e}", out.display());
    for e in entries {
        match &e.contents {
            None => zip.add_directory(e.name.as_str(), options.unix_permissions(e.mode)).map_err(zerr)?,
            Some(bytes) => {
                zip.start_file(e.name.as_str(), options.unix_permissions(e.mode)).map_err(zerr)?;
                zip.write_all(bytes).map_err(ioerr)?;
            }
        }
    }
    zip.finish().map_err(zerr)?;
    fs::rename(&tmp, out).map_err(|e| format!("cannot move {} to {}: {e}", tmp.display(), out.display()))
}

/// A crate compiled into the binaries: name, version, licence expression, its licence files.
struct ThirdParty {
    name: String,
    version: String,
    license: String,
    files: Vec<PathBuf>,
}

/// The crates compiled into the library on the three platforms: `cargo tree` of the normal
/// dependencies, without proc-macros (they run at compile time only); their licences and
/// source directories from `cargo metadata`.
fn third_party() -> Result<Vec<ThirdParty>> {
    let mut tree = cargo();
    tree.args(["tree", "-q", "-p", "magpipe", "-e", "normal,no-proc-macro", "--prefix", "none", "-f", "{p}"]);
    for p in &PLATFORMS {
        tree.args(["--target", p.triple]);
    }
    let seen: BTreeSet<(String, String)> = output(&mut tree)?
        .lines()
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            Some((w.next()?.to_string(), w.next()?.strip_prefix('v')?.to_string()))
        })
        .filter(|(name, _)| name != "magpipe")
        .collect();
    let mut cmd = cargo();
    cmd.args(["metadata", "--format-version", "1"]);
    let meta: serde_json::Value = serde_json::from_str(&output(&mut cmd)?).map_err(|e| format!("cargo metadata: {e}"))?;
    let packages = meta["packages"].as_array().ok_or("cargo metadata: no packages")?;
    let mut out = Vec::new();
    for (name, version) in &seen {
        let p = packages
            .iter()
            .find(|p| p["name"] == name.as_str() && p["version"] == version.as_str())
            .ok_or(format!("cargo metadata does not list {name} {version}"))?;
        let dir = Path::new(p["manifest_path"].as_str().unwrap_or("")).parent().map(Path::to_path_buf).unwrap_or_default();
        let mut files: Vec<PathBuf> = fs::read_dir(&dir)
            .map(|d| {
                d.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|f| {
                        let n = f.file_name().map(|n| n.to_string_lossy().to_uppercase()).unwrap_or_default();
                        f.is_file()
                            && (n.starts_with("LICENSE") || n.starts_with("LICENCE") || n.starts_with("COPYING") || n.starts_with("NOTICE"))
                    })
                    .collect()
            })
            .unwrap_or_default();
        files.sort();
        out.push(ThirdParty {
            name: p["name"].as_str().unwrap_or("").to_string(),
            version: p["version"].as_str().unwrap_or("").to_string(),
            license: p["license"].as_str().unwrap_or("(none given)").to_string(),
            files,
        });
    }
    out.sort_by(|a, b| (&a.name, &a.version).cmp(&(&b.name, &b.version)));
    Ok(out)
}

/// Debian's copyright file of the mingw-w64 runtime, whose start-up code and helpers the Windows
/// binary contains.
const MINGW_COPYRIGHT: &str = "/usr/share/doc/mingw-w64-x86-64-dev/copyright";

/// documentation/licenses/: license.txt (the entry point) and the texts, own and third-party.
fn licence_entries(entries: &mut Vec<Entry>) -> Result<()> {
    let read = |p: &Path| fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display()));
    let crates = third_party()?;
    let mut text = String::from(
        "MagPipe.fmu (magpipe) is licensed under either of

  * the MIT licence (LICENSE-MIT.txt), or
  * the Apache License, Version 2.0 (LICENSE-APACHE.txt),

at your option (SPDX-License-Identifier: MIT OR Apache-2.0).

The binaries also contain the Rust standard library (MIT OR Apache-2.0) and these crates, each
under its own licence; their licence files are in third-party/<crate>-<version>/:

",
    );
    for c in &crates {
        let _ = writeln!(text, "  {} {}: {}", c.name, c.version, c.license);
        for f in &c.files {
            let name = f.file_name().expect("a file").to_string_lossy();
            entries.push(Entry::file(&format!("documentation/licenses/third-party/{}-{}/{name}", c.name, c.version), read(f)?, 0o644));
        }
    }
    if Path::new(MINGW_COPYRIGHT).is_file() {
        text.push_str(
            "\nThe Windows binary contains start-up code and helpers of the mingw-w64 runtime (public domain,\n\
             ZPL-2.1 and other permissive licences): third-party/mingw-w64/copyright.\n",
        );
        entries.push(Entry::file("documentation/licenses/third-party/mingw-w64/copyright", read(Path::new(MINGW_COPYRIGHT))?, 0o644));
    } else {
        println!("xtask: {MINGW_COPYRIGHT} is missing: the FMU lists the mingw-w64 runtime without its copyright file");
        text.push_str("\nThe Windows binary contains start-up code and helpers of the mingw-w64 runtime (public domain,\nZPL-2.1 and other permissive licences).\n");
    }
    entries.push(Entry::file("documentation/licenses/license.txt", text.into_bytes(), 0o644));
    entries.push(Entry::file("documentation/licenses/LICENSE-MIT.txt", read(&root().join("LICENSE-MIT"))?, 0o644));
    entries.push(Entry::file("documentation/licenses/LICENSE-APACHE.txt", read(&root().join("LICENSE-APACHE"))?, 0o644));
    Ok(())
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// What documentation/index.html says of MagPipePhysical beyond MagPipe's page.
const PHYSICAL_NOTE: &str = "<p>This is <b>MagPipePhysical</b>: the same model and library with a physical pipe in SI \
units. Its parameters are the pipe's properties (length <code>L</code>, diameters, the rubber's modulus and density, the \
particles' volume fraction and density, the composite's remanence <code>composite_remanence</code>, the Kelvin-Voigt \
coefficient, the fluid's density and gravity); the groups <code>beta</code>, <code>gamma</code>, <code>mu</code>, \
<code>P_per_Ba</code>, <code>T0</code> and the flow speed per unit of v, <code>U_per_v</code>, are calculated parameters \
(the paper's eq. 20, 35, 36). The flow input is the flow speed <code>U</code> in m/s (v = U / U_per_v is an output), and \
the critical flow speed <code>critical_flow_speed</code> is in m/s. Where the text below speaks of v, P or the critical \
velocity, read U = U_per_v v, Ba = P / P_per_Ba and critical_flow_speed; the validated ranges are 20 U_per_v and \
20 / P_per_Ba, stated for the pipe at initialisation (logSolver).</p>";

/// documentation/index.html: `dist/documentation/index.html.in` with the tables of the model
/// description `xml` of `variant` filled in.
fn documentation_index(xml: &str, variant: Variant) -> Result<String> {
    let template_path = root().join("dist/documentation/index.html.in");
    let template = fs::read_to_string(&template_path).map_err(|e| format!("cannot read {}: {e}", template_path.display()))?;
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("the model description: {e}"))?;
    let md = doc.root_element();
    fn child<'a, 'i>(node: roxmltree::Node<'a, 'i>, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
        node.children().find(|c| c.has_tag_name(name))
    }
    let variables: Vec<_> =
        child(md, "ModelVariables").ok_or("no ModelVariables")?.children().filter(|c| c.has_tag_name("ScalarVariable")).collect();

    let table = |filter: &dyn Fn(&roxmltree::Node<'_, '_>) -> bool| -> String {
        let mut t = String::from(
            "<table>\n<tr><th>name</th><th>value reference</th><th>type</th><th>variability</th><th>unit</th><th>start</th><th>range</th><th>description</th></tr>\n",
        );
        for v in variables.iter().filter(|v| filter(v)) {
            let ty = v.children().find(|c| c.is_element()).expect("build.rs checks every variable has a type");
            let a = |n: &str| ty.attribute(n).unwrap_or("");
            let type_name = match ty.attribute("declaredType") {
                Some(d) => format!("{} {d}", ty.tag_name().name()),
                None => ty.tag_name().name().to_string(),
            };
            let unit = match (a("unit"), a("displayUnit")) {
                ("", _) => String::new(),
                (u, "") => u.to_string(),
                (u, d) => format!("{u} (shown in {d})"),
            };
            let range = match (a("min"), a("max")) {
                ("", "") => String::new(),
                (lo, hi) => format!("{lo} .. {hi}"),
            };
            let _ = writeln!(
                t,
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(v.attribute("name").unwrap_or("")),
                escape(v.attribute("valueReference").unwrap_or("")),
                escape(&type_name),
                escape(v.attribute("variability").unwrap_or("continuous")),
                escape(&unit),
                escape(a("start")),
                escape(&range),
                escape(v.attribute("description").unwrap_or("")),
            );
        }
        t.push_str("</table>");
        t
    };
    fn causality<'a>(v: &roxmltree::Node<'a, '_>) -> &'a str {
        v.attribute("causality").unwrap_or("local")
    }

    let mut units = String::from("<table>\n<tr><th>unit</th><th>SI base units</th><th>display units</th></tr>\n");
    if let Some(defs) = child(md, "UnitDefinitions") {
        for u in defs.children().filter(|c| c.has_tag_name("Unit")) {
            let base = u
                .children()
                .find(|c| c.has_tag_name("BaseUnit"))
                .map(|b| b.attributes().map(|a| format!("{}^{}", a.name(), a.value())).collect::<Vec<_>>().join(" "))
                .unwrap_or_default();
            let display = u
                .children()
                .filter(|c| c.has_tag_name("DisplayUnit"))
                .map(|d| {
                    format!(
                        "{} = {} x {}",
                        d.attribute("name").unwrap_or(""),
                        d.attribute("factor").unwrap_or("1"),
                        u.attribute("name").unwrap_or("")
                    )
                })
                .collect::<Vec<_>>()
                .join(", ");
            let base = if base.is_empty() { "dimensionless".to_string() } else { base };
            let _ = writeln!(
                units,
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td></tr>",
                escape(u.attribute("name").unwrap_or("")),
                escape(&base),
                escape(&display)
            );
        }
    }
    units.push_str("</table>");

    let mut types = String::from("<table>\n<tr><th>type</th><th>value</th><th>item</th><th>meaning</th></tr>\n");
    if let Some(defs) = child(md, "TypeDefinitions") {
        for t in defs.children().filter(|c| c.has_tag_name("SimpleType")) {
            for item in t.descendants().filter(|c| c.has_tag_name("Item")) {
                let _ = writeln!(
                    types,
                    "<tr><td><code>{}</code></td><td>{}</td><td><code>{}</code></td><td>{}</td></tr>",
                    escape(t.attribute("name").unwrap_or("")),
                    escape(item.attribute("value").unwrap_or("")),
                    escape(item.attribute("name").unwrap_or("")),
                    escape(item.attribute("description").unwrap_or("")),
                );
            }
        }
    }
    types.push_str("</table>");

    let categories = child(md, "LogCategories")
        .map(|c| {
            c.children().filter_map(|c| c.attribute("name")).map(|n| format!("<code>{}</code>", escape(n))).collect::<Vec<_>>().join(", ")
        })
        .unwrap_or_default();
    let experiment = child(md, "DefaultExperiment")
        .map(|e| {
            [("startTime", "start", " s"), ("stopTime", "stop", " s"), ("stepSize", "step", " s"), ("tolerance", "tolerance", "")]
                .iter()
                .filter_map(|(k, name, unit)| e.attribute(*k).map(|v| format!("{name} {v}{unit}")))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_else(|| "none".into());
    let platforms = PLATFORMS
        .iter()
        .map(|p| {
            format!("<li><code>binaries/{}/{}</code>: {}</li>", p.folder, p.name.replace("MagPipe", variant.model_identifier()), p.what)
        })
        .collect::<Vec<_>>()
        .join("\n");

    let replacements = [
        ("@VERSION@", escape(md.attribute("version").unwrap_or(""))),
        ("@GUID@", escape(md.attribute("guid").unwrap_or(""))),
        ("@IDENTIFIER@", variant.model_identifier().to_string()),
        ("@PHYSICAL@", if variant == Variant::Physical { PHYSICAL_NOTE.to_string() } else { String::new() }),
        ("@EXPERIMENT@", escape(&experiment)),
        ("@PLATFORMS@", platforms),
        ("@INPUTS@", table(&|v| causality(v) == "input")),
        ("@OUTPUTS@", table(&|v| causality(v) == "output")),
        ("@PARAMETERS@", table(&|v| matches!(causality(v), "parameter" | "calculatedParameter"))),
        ("@STATES@", table(&|v| causality(v) == "local")),
        ("@UNITS@", units),
        ("@TYPES@", types),
        ("@CATEGORIES@", categories),
    ];
    let mut html = template;
    for (marker, text) in replacements {
        if !html.contains(marker) {
            return Err(format!("{}: no {marker}", template_path.display()));
        }
        html = html.replace(marker, &text);
    }
    if let Some(at) = html.find('@') {
        return Err(format!("{}: unreplaced marker near {:?}", template_path.display(), &html[at..(at + 20).min(html.len())]));
    }
    Ok(html)
}

/// Output of a command (stdout), or Err with its stderr.
fn output(cmd: &mut Command) -> Result<String> {
    let out = cmd.output().map_err(|e| format!("cannot run {cmd:?}: {e}"))?;
    if !out.status.success() {
        return Err(format!("{cmd:?} failed with {}: {}", out.status, String::from_utf8_lossy(&out.stderr).trim()));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Names of the defined dynamic symbols in `nm -D --defined-only` output.
fn nm_defined(text: &str) -> BTreeSet<String> {
    text.lines().filter_map(|l| l.split_whitespace().last()).map(|s| s.split('@').next().unwrap_or(s).to_string()).collect()
}

/// The newest GLIBC_x.y[.z] symbol version named in `objdump -T` output.
fn max_glibc(text: &str) -> Option<Vec<u32>> {
    text.split(|c: char| c.is_whitespace() || c == '(' || c == ')')
        .filter_map(|w| w.strip_prefix("GLIBC_"))
        .filter_map(|v| v.split('.').map(|n| n.parse().ok()).collect::<Option<Vec<u32>>>())
        .max()
}

/// The NEEDED entries of `readelf -d` output.
fn elf_needed(text: &str) -> Vec<String> {
    text.lines().filter(|l| l.contains("(NEEDED)")).filter_map(|l| Some(l.split('[').nth(1)?.split(']').next()?.to_string())).collect()
}

/// Section names in `readelf -S -W` output.
fn elf_sections(text: &str) -> Vec<String> {
    text.lines().filter_map(|l| Some(l.split(']').nth(1)?.split_whitespace().next()?.to_string())).collect()
}

/// (exported names, imported DLLs) in `objdump -p` output of a PE file.
fn pe_exports_imports(text: &str) -> (BTreeSet<String>, Vec<String>) {
    let imports = text.lines().filter_map(|l| l.trim().strip_prefix("DLL Name:")).map(|s| s.trim().to_string()).collect();
    let mut exports = BTreeSet::new();
    let mut in_names = false;
    for line in text.lines() {
        if line.contains("[Ordinal/Name Pointer] Table") {
            in_names = true;
        } else if in_names {
            match line.trim().strip_prefix('[').and_then(|r| r.split_once(']')) {
                Some((_, name)) => {
                    exports.insert(name.trim().to_string());
                }
                None => in_names = false,
            }
        }
    }
    (exports, imports)
}

/// Section names in `objdump -h` output of a PE file.
fn pe_sections(text: &str) -> Vec<String> {
    text.lines()
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            w.next()?.parse::<u32>().ok()?;
            w.next().map(str::to_string)
        })
        .collect()
}

fn symbol_set_text(found: &BTreeSet<String>) -> (bool, String) {
    let wanted: BTreeSet<String> = FMI2_FUNCTIONS.iter().chain(&FMI3_FUNCTIONS).map(|s| s.to_string()).collect();
    let extra: Vec<_> = found.difference(&wanted).cloned().collect();
    let lacking: Vec<_> = wanted.difference(found).cloned().collect();
    if extra.is_empty() && lacking.is_empty() {
        (true, format!("exactly the {} FMI 2.0 and {} FMI 3.0 functions, nothing else", FMI2_FUNCTIONS.len(), FMI3_FUNCTIONS.len()))
    } else {
        (false, format!("{} symbols; not FMI: {extra:?}; missing: {lacking:?}", found.len()))
    }
}

/// The checks of the binaries themselves.
fn check_binaries(report: &mut Report) {
    for p in &PLATFORMS {
        let lib = library_path(p);
        let size = fs::metadata(&lib).map(|m| m.len()).unwrap_or(0);
        report.check(
            format!("size {}", p.folder),
            size > 0 && size < MAX_LIBRARY_BYTES,
            format!("{} bytes (limit {MAX_LIBRARY_BYTES})", size),
        );
        if p.triple.ends_with("windows-gnu") {
            match output(Command::new("objdump").arg("-p").arg(&lib)) {
                Ok(text) => {
                    let (exports, imports) = pe_exports_imports(&text);
                    let (ok, t) = symbol_set_text(&exports);
                    report.check(format!("exports {}", p.folder), ok, format!("objdump -p: {t}"));
                    let foreign: Vec<_> = imports.iter().filter(|d| !WINDOWS_SYSTEM_DLLS.contains(&d.to_lowercase().as_str())).collect();
                    report.check(
                        format!("imports {}", p.folder),
                        foreign.is_empty() && !imports.is_empty(),
                        if foreign.is_empty() {
                            format!("system DLLs only: {}", imports.join(", "))
                        } else {
                            format!("not part of Windows: {foreign:?}")
                        },
                    );
                }
                Err(e) => report.add(format!("exports {}", p.folder), Outcome::Fail(e)),
            }
            match output(Command::new("objdump").arg("-h").arg(&lib)) {
                Ok(text) => {
                    let debug: Vec<_> = pe_sections(&text).into_iter().filter(|s| s.starts_with(".debug") || s == ".symtab").collect();
                    report.check(
                        format!("stripped {}", p.folder),
                        debug.is_empty(),
                        if debug.is_empty() { "no debug sections".into() } else { format!("{debug:?}") },
                    );
                }
                Err(e) => report.add(format!("stripped {}", p.folder), Outcome::Fail(e)),
            }
            continue;
        }
        match output(Command::new("nm").args(["-D", "--defined-only"]).arg(&lib)) {
            Ok(text) => {
                let (ok, t) = symbol_set_text(&nm_defined(&text));
                report.check(format!("exports {}", p.folder), ok, format!("nm -D --defined-only: {t}"));
            }
            Err(e) => report.add(format!("exports {}", p.folder), Outcome::Fail(e)),
        }
        match output(Command::new("objdump").arg("-T").arg(&lib)) {
            Ok(text) => {
                let max = max_glibc(&text);
                let baseline = vec![GLIBC_BASELINE.0, GLIBC_BASELINE.1];
                let shown =
                    max.as_ref().map(|v| v.iter().map(u32::to_string).collect::<Vec<_>>().join(".")).unwrap_or_else(|| "none".into());
                report.check(
                    format!("glibc {}", p.folder),
                    max.as_ref().is_some_and(|m| *m <= baseline),
                    format!("newest symbol version GLIBC_{shown} (baseline {}.{})", GLIBC_BASELINE.0, GLIBC_BASELINE.1),
                );
            }
            Err(e) => report.add(format!("glibc {}", p.folder), Outcome::Fail(e)),
        }
        match output(Command::new("readelf").arg("-d").arg(&lib)) {
            Ok(text) => {
                let needed = elf_needed(&text);
                let foreign: Vec<_> = needed.iter().filter(|n| !LINUX_NEEDED.contains(&n.as_str())).collect();
                report.check(
                    format!("needs {}", p.folder),
                    foreign.is_empty() && !needed.is_empty(),
                    if foreign.is_empty() {
                        format!("glibc only: {}", needed.join(", "))
                    } else {
                        format!("not part of glibc: {foreign:?}")
                    },
                );
            }
            Err(e) => report.add(format!("needs {}", p.folder), Outcome::Fail(e)),
        }
        match output(Command::new("readelf").args(["-S", "-W"]).arg(&lib)) {
            Ok(text) => {
                let sections = elf_sections(&text);
                let bad: Vec<_> = sections.iter().filter(|s| s.starts_with(".debug") || *s == ".symtab").collect();
                report.check(
                    format!("stripped {}", p.folder),
                    bad.is_empty() && sections.iter().any(|s| s == ".dynsym"),
                    if bad.is_empty() { "no .symtab, no debug sections".into() } else { format!("{bad:?}") },
                );
            }
            Err(e) => report.add(format!("stripped {}", p.folder), Outcome::Fail(e)),
        }
    }
}

/// The driver of `dist/driver` for `p`'s platform.
fn build_driver(p: &Platform, tools: &Path) -> Result<PathBuf> {
    let mut c = if p.zig { cargo_with_tools(tools) } else { cargo() };
    let target = if p.zig && p.run != Run::Native {
        format!("{}.{}.{}", p.triple, GLIBC_BASELINE.0, GLIBC_BASELINE.1)
    } else {
        p.triple.to_string()
    };
    c.args([if p.zig && p.run != Run::Native { "zigbuild" } else { "build" }, "-p", "fmu-driver", "--target", &target, "--target-dir"])
        .arg(dist_build_dir());
    if p.triple.ends_with("windows-gnu") {
        c.env(format!("CARGO_TARGET_{}_LINKER", p.triple.to_uppercase().replace('-', "_")), "x86_64-w64-mingw32-gcc");
    }
    run(&mut c)?;
    let exe = if p.triple.contains("windows") { "fmu-driver.exe" } else { "fmu-driver" };
    Ok(dist_build_dir().join(p.triple).join("debug").join(exe))
}

/// `Z:\...` of an absolute path, for a Windows program under wine (Z: is / in a default prefix).
fn wine_path(p: &Path) -> String {
    format!("Z:{}", p.to_string_lossy().replace('/', "\\"))
}

/// The stand-in bcryptprimitives.dll (dist/wine/bcryptprimitives.c) next to `exe`.
fn wine_stub(exe: &Path) -> Result<()> {
    let out = exe.parent().expect("the driver is in a directory").join("bcryptprimitives.dll");
    run(Command::new("x86_64-w64-mingw32-gcc").args(["-O2", "-shared", "-o"]).arg(&out).arg(root().join("dist/wine/bcryptprimitives.c")))
}

/// The command that runs `driver` on `lib` for `p`'s platform.
fn driver_command(p: &Platform, driver: &Path, unpacked: &Path, lib: &Path, scene: &str) -> Command {
    let mut c = match p.run {
        Run::Native => Command::new(driver),
        Run::Wine => {
            let mut c = Command::new("wine");
            c.arg(driver)
                .env("WINEPREFIX", dist_build_dir().join("wine-prefix"))
                .env("WINEDEBUG", "-all")
                .env("WINEDLLOVERRIDES", "bcryptprimitives=n;mscoree,mshtml=")
                .env_remove("DISPLAY");
            c
        }
        Run::Qemu => {
            let mut c = Command::new("qemu-aarch64");
            c.args(["-L", AARCH64_SYSROOT]).arg(driver);
            c
        }
    };
    let arg = |path: &Path| if p.run == Run::Wine { wine_path(path) } else { path.to_string_lossy().into_owned() };
    c.arg(arg(unpacked)).arg(arg(lib)).args(["--scene", scene]);
    c
}

/// A tip trace printed by the driver.
#[derive(Debug)]
struct Trace {
    critical_velocity: f64,
    /// (time, zeta1, eta1)
    points: Vec<[f64; 3]>,
}

fn parse_trace(text: &str) -> Result<Trace> {
    let mut critical_velocity = f64::NAN;
    let mut points = Vec::new();
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("# critical_velocity ") {
            critical_velocity = v.trim().parse().map_err(|e| format!("critical_velocity {v}: {e}"))?;
        } else if !line.starts_with('#') && !line.trim().is_empty() {
            let n: Vec<f64> = line
                .split_whitespace()
                .map(str::parse)
                .collect::<std::result::Result<_, _>>()
                .map_err(|e| format!("trace line {line:?}: {e}"))?;
            let point: [f64; 3] = n.try_into().map_err(|_| format!("trace line {line:?}: not 3 numbers"))?;
            if !point.iter().all(|x| x.is_finite()) {
                return Err(format!("trace line {line:?}: not finite"));
            }
            points.push(point);
        }
    }
    if points.is_empty() || !critical_velocity.is_finite() {
        return Err("no trace (or no critical_velocity) in the driver's output".into());
    }
    Ok(Trace { critical_velocity, points })
}

/// Largest |difference| of zeta1 and eta1 over the points with time in [from, to).
fn max_difference(a: &Trace, b: &Trace, from: f64, to: f64) -> Result<f64> {
    if a.points.len() != b.points.len() {
        return Err(format!("{} points against {}", b.points.len(), a.points.len()));
    }
    let mut max: f64 = 0.0;
    for (x, y) in a.points.iter().zip(&b.points) {
        if x[0] != y[0] {
            return Err(format!("time {} against {}", y[0], x[0]));
        }
        if x[0] >= from && x[0] < to {
            max = max.max((x[1] - y[1]).abs()).max((x[2] - y[2]).abs());
        }
    }
    Ok(max)
}

/// (min, max) of eta1 over the points with time >= from.
fn eta1_extremes(t: &Trace, from: f64) -> (f64, f64) {
    t.points.iter().filter(|p| p[0] >= from).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[2]), hi.max(p[2])))
}

/// The flutter scene (constant v = 10 from a definite perturbation): the whole trace agrees.
fn compare_flutter(native: &Trace, other: &Trace) -> (bool, String) {
    match max_difference(native, other, f64::NEG_INFINITY, f64::INFINITY) {
        Ok(d) => {
            (d <= TRACE_TOLERANCE, format!("max |difference| {d:.1e} over {} points (tolerance {TRACE_TOLERANCE:e})", native.points.len()))
        }
        Err(e) => (false, e),
    }
}

/// The ramp scene (the default scene: v raised from 0 to 10 over 60 s): up to the flutter onset
/// at v = v_cr the traces agree to TRACE_TOLERANCE. Past it the flutter grows from rounding
/// noise, the unstable mode amplifies the last-bit differences of the platforms' maths libraries
/// (sin, cos, exp, pow) at its growth rate, and the traces part in phase; the extremes of eta1
/// over the last 5 s must still agree to FLUTTER_EXTREMES_TOLERANCE.
fn compare_ramp(native: &Trace, other: &Trace) -> (bool, String) {
    let stop = native.points.last().map_or(0.0, |p| p[0]);
    let onset = native.critical_velocity / 10.0 * stop;
    let (before, after) =
        match (max_difference(native, other, f64::NEG_INFINITY, onset), max_difference(native, other, onset, f64::INFINITY)) {
            (Ok(b), Ok(a)) => (b, a),
            (Err(e), _) | (_, Err(e)) => return (false, e),
        };
    let (n, o) = (eta1_extremes(native, stop - 5.0), eta1_extremes(other, stop - 5.0));
    let extremes = (n.0 - o.0).abs().max((n.1 - o.1).abs());
    let ok = before <= TRACE_TOLERANCE && extremes <= FLUTTER_EXTREMES_TOLERANCE;
    let text = if before == 0.0 && after == 0.0 {
        format!("bit-identical over {} points", native.points.len())
    } else {
        format!(
            "max |difference| {before:.1e} up to the flutter onset (t = {onset:.1} s, tolerance {TRACE_TOLERANCE:e}), {after:.1e} after it; \
             eta1 over the last 5 s in [{:.4}, {:.4}] against [{:.4}, {:.4}] natively (tolerance {FLUTTER_EXTREMES_TOLERANCE})",
            o.0, o.1, n.0, n.1
        )
    };
    (ok, text)
}

/// The sanity of the native trace itself: the flutter scene settles on the paper's limit cycle
/// (eta1 in [-0.54, 0.56] at P = 10, alpha = pi/3, v = 10), and the ramp scene's pipe starts
/// deflected and flutters by the end. `label` is the FMU's prefix of the check names ("" for
/// MagPipe; MagPipePhysical's default pipe has the paper's groups to three digits).
fn check_native(report: &mut Report, label: &str, ramp: &Trace, flutter: &Trace) {
    let stop = flutter.points.last().map_or(0.0, |p| p[0]);
    let (lo, hi) = eta1_extremes(flutter, stop - 10.0);
    report.check(
        format!("{label}limit cycle linux64"),
        (lo + 0.54).abs() < 0.01 && (hi - 0.56).abs() < 0.01,
        format!("flutter scene, last 10 s: eta1 in [{lo:.4}, {hi:.4}] (paper: [-0.54, 0.56], tolerance 0.01)"),
    );
    let first = ramp.points[0];
    let stop = ramp.points.last().map_or(0.0, |p| p[0]);
    let (lo, hi) = eta1_extremes(ramp, stop - 5.0);
    report.check(
        format!("{label}ramp scene linux64"),
        first[2] > 0.1 && hi - lo > 0.5 && (7.0..7.1).contains(&ramp.critical_velocity),
        format!(
            "eta1(0) = {:.4} (the deflected equilibrium), v_cr = {:.4}, eta1 over the last 5 s in [{lo:.4}, {hi:.4}]",
            first[2], ramp.critical_velocity
        ),
    );
}

/// The prefix of a variant's check names: "" for MagPipe, "MagPipePhysical " for MagPipePhysical.
fn label(variant: Variant) -> String {
    match variant {
        Variant::Regular => String::new(),
        Variant::Physical => format!("{} ", variant.model_identifier()),
    }
}

/// The scene runs of every platform, for MagPipe.fmu and MagPipePhysical.fmu, each compared
/// with the native one of its FMU.
fn check_runs(report: &mut Report, tools: &Path) -> Result<()> {
    let mut unpacked_dirs = Vec::new();
    for variant in Variant::ALL {
        let fmu = dist_fmu(variant, false);
        let unpacked = dist_build_dir().join(format!("unpacked-{}", variant.model_identifier()));
        if unpacked.exists() {
            fs::remove_dir_all(&unpacked).map_err(|e| format!("cannot remove {}: {e}", unpacked.display()))?;
        }
        let file = fs::File::open(&fmu).map_err(|e| format!("cannot open {}: {e}", fmu.display()))?;
        zip::ZipArchive::new(file).and_then(|mut z| z.extract(&unpacked)).map_err(|e| format!("cannot unpack {}: {e}", fmu.display()))?;
        unpacked_dirs.push((variant, unpacked));
    }

    // Each platform's driver, then the two scenes of each FMU, one run at a time (the timings
    // are each run's own; wine's first run also creates its prefix).
    let mut traces: Vec<(Variant, &Platform, &str, Result<Trace>)> = Vec::new();
    for p in &PLATFORMS {
        let missing = missing_run_tools(p.run);
        if !missing.is_empty() {
            report.add(format!("run {}", p.folder), Outcome::Skip(format!("missing {}", missing.join(", "))));
            continue;
        }
        let driver = build_driver(p, tools)?;
        if p.run == Run::Wine {
            wine_stub(&driver)?;
        }
        for (variant, unpacked) in &unpacked_dirs {
            let (folder, name) = library_entry(p, *variant, false);
            let lib = unpacked.join("binaries").join(folder).join(name);
            let id = variant.model_identifier();
            for scene in ["ramp", "flutter"] {
                let out = dist_build_dir().join(format!("trace-{id}-{}-{scene}.txt", p.folder));
                let err = dist_build_dir().join(format!("trace-{id}-{}-{scene}.log", p.folder));
                let mut cmd = driver_command(p, &driver, unpacked, &lib, scene);
                let open = |f: &Path| fs::File::create(f).map_err(|e| format!("cannot create {}: {e}", f.display()));
                cmd.stdout(open(&out)?).stderr(open(&err)?).stdin(Stdio::null());
                let started = std::time::Instant::now();
                let status = cmd.status().map_err(|e| format!("cannot run {cmd:?}: {e}"))?;
                let seconds = started.elapsed().as_secs_f64();
                let log = fs::read_to_string(&err).unwrap_or_default();
                let trace = if status.success() {
                    fs::read_to_string(&out).map_err(|e| e.to_string()).and_then(|t| parse_trace(&t))
                } else {
                    Err(format!("{status}: {}", log.lines().rev().take(5).collect::<Vec<_>>().join(" | ")))
                };
                let check = format!("{}run {} {scene}", label(*variant), p.folder);
                match &trace {
                    Ok(t) => report.add(check, Outcome::Pass(format!("{} points in {seconds:.1} s ({})", t.points.len(), out.display()))),
                    Err(e) => report.add(check, Outcome::Fail(e.clone())),
                }
                traces.push((*variant, p, scene, trace));
            }
        }
    }
    if which("wineserver").is_some() {
        // wineserver lingers a few seconds after the last wine process; wait for it.
        let _ = Command::new("wineserver").arg("-w").env("WINEPREFIX", dist_build_dir().join("wine-prefix")).status();
    }
    for variant in Variant::ALL {
        let find = |folder: &str, scene: &str| {
            traces.iter().find(|(v, p, s, _)| *v == variant && p.folder == folder && *s == scene).and_then(|(_, _, _, t)| t.as_ref().ok())
        };
        let label = label(variant);
        let (Some(ramp), Some(flutter)) = (find("linux64", "ramp"), find("linux64", "flutter")) else {
            report.add(format!("{label}traces"), Outcome::Fail("no native trace to compare with".into()));
            continue;
        };
        check_native(report, &label, ramp, flutter);
        for p in PLATFORMS.iter().filter(|p| p.run != Run::Native) {
            if let Some(t) = find(p.folder, "ramp") {
                let (ok, text) = compare_ramp(ramp, t);
                report.check(format!("{label}trace {} ramp", p.folder), ok, text);
            }
            if let Some(t) = find(p.folder, "flutter") {
                let (ok, text) = compare_flutter(flutter, t);
                report.check(format!("{label}trace {} flutter", p.folder), ok, text);
            }
        }
    }
    Ok(())
}

/// Every distribution FMU holds the checked libraries, byte for byte, under its own
/// modelIdentifier, and the model description of its variant and FMI version.
fn check_archives(report: &mut Report) {
    for (variant, fmi3) in FMUS {
        let path = dist_fmu(variant, fmi3);
        let name = format!("archive {}", path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default());
        let result = (|| -> Result<String> {
            let file = fs::File::open(&path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
            let mut z = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", path.display()))?;
            let mut read = |member: &str| -> Result<Vec<u8>> {
                let mut f = z.by_name(member).map_err(|e| format!("{member}: {e}"))?;
                let mut bytes = Vec::new();
                std::io::Read::read_to_end(&mut f, &mut bytes).map_err(|e| format!("{member}: {e}"))?;
                Ok(bytes)
            };
            let modes = variables::DEFAULT_MODES;
            let xml = if fmi3 { fmi3::model_description_of(variant, modes)? } else { fmi2::model_description_of(variant, modes)? };
            if read("modelDescription.xml")? != xml.into_bytes() {
                return Err("modelDescription.xml is not the one of its variant".into());
            }
            let mut members = Vec::new();
            for p in &PLATFORMS {
                let (folder, lib) = library_entry(p, variant, fmi3);
                let member = format!("binaries/{folder}/{lib}");
                let built = fs::read(library_path(p)).map_err(|e| format!("{}: {e}", library_path(p).display()))?;
                if read(&member)? != built {
                    return Err(format!("{member} is not the checked library {}", library_path(p).display()));
                }
                members.push(member);
            }
            Ok(format!("the checked libraries as {}", members.join(", ")))
        })();
        match result {
            Ok(text) => report.add(name, Outcome::Pass(text)),
            Err(e) => report.add(name, Outcome::Fail(e)),
        }
    }
}

/// Build target/dist/MagPipe.fmu and check it; Err if a check fails.
fn build_and_check(mode: Mode) -> Result<PathBuf> {
    let missing = missing_build_tools();
    if !missing.is_empty() {
        return Err(format!("cannot build the distribution FMU, missing: {}", missing.join("; ")));
    }
    let tools = zig_tools()?;
    let started = std::time::Instant::now();
    build_libraries(&tools)?;
    let fmu = assemble()?;
    println!("xtask: wrote {} ({:.0} s)", fmu.display(), started.elapsed().as_secs_f64());
    let mut report = Report::default();
    check_binaries(&mut report);
    check_archives(&mut report);
    check_runs(&mut report, &tools)?;
    report.finish(mode)?;
    println!("xtask: built and checked {} in {:.0} s", fmu.display(), started.elapsed().as_secs_f64());
    Ok(fmu)
}

/// `cargo xtask dist`.
pub fn run_dist(args: &[String]) -> Result<()> {
    if !args.is_empty() {
        return Err("usage: cargo xtask dist".into());
    }
    let mode = match mode()? {
        Mode::Skip => Mode::Auto,
        m => m,
    };
    build_and_check(mode).map(|_| ())
}

/// For `cargo xtask test`: Ok(Ok(the FMU)) when built and checked, Ok(Err(why)) when skipped
/// (printed), Err when a check failed.
pub fn for_test() -> Result<std::result::Result<PathBuf, String>> {
    let mode = mode()?;
    let skip = |why: String| {
        println!("dist: SKIPPED the distribution FMU and its checks: {why}");
        Ok(Err(why))
    };
    if mode == Mode::Skip {
        return skip("MAGPIPE_DIST=0".into());
    }
    let missing = missing_build_tools();
    if !missing.is_empty() {
        let why = format!("missing {}", missing.join("; "));
        return if mode == Mode::Require { Err(format!("dist: {why} (MAGPIPE_DIST=1)")) } else { skip(why) };
    }
    if let Err(e) = zig_tools() {
        let why = format!("cannot install cargo-zigbuild and zig from {TOOLS_REQUIREMENTS}: {e}");
        return if mode == Mode::Require { Err(why) } else { skip(why) };
    }
    build_and_check(mode).map(Ok)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_nm_objdump_and_readelf() {
        let nm = "000000000008bbb0 T fmi2CancelStep\n000000000008bc30 T fmi2DoStep@@V1\n";
        assert_eq!(nm_defined(nm), ["fmi2CancelStep", "fmi2DoStep"].iter().map(|s| s.to_string()).collect());
        let objdump = "0000000000000000      DF *UND*  0000000000000000 (GLIBC_2.14) memcpy\n\
                       0000000000000000      DF *UND*  0000000000000000  GLIBC_2.2.5 free\n\
                       0000000000000000      DF *UND*  0000000000000000  GLIBC_2.3.4 __xpg_strerror_r\n";
        assert_eq!(max_glibc(objdump), Some(vec![2, 14]));
        assert_eq!(max_glibc("0 DF *UND* (GLIBC_2.34) x\n0 DF *UND* (GLIBC_2.4) y"), Some(vec![2, 34]));
        assert!(vec![2, 14] <= vec![2, 17] && vec![2, 17, 1] > vec![2, 17] && vec![2, 34] > vec![2, 17]);
        let readelf =
            " 0x0000000000000001 (NEEDED)             Shared library: [libm.so.6]\n 0x000000000000000e (SONAME) Library soname: [x]\n";
        assert_eq!(elf_needed(readelf), ["libm.so.6"]);
        let sections =
            "  [ 1] .dynsym           DYNSYM          0000000000000200 000200 000a68 18   A  2   1  8\n  [25] .symtab SYMTAB 0 0 0\n";
        assert_eq!(elf_sections(sections), [".dynsym", ".symtab"]);
    }

    #[test]
    fn reads_pe_exports_and_imports() {
        let text = "\tDLL Name: KERNEL32.dll\n\tvma:  Hint/Ord Member-Name Bound-To\n\tDLL Name: libgcc_s_seh-1.dll\n\
                    [Ordinal/Name Pointer] Table\n\t[   0] fmi2CancelStep\n\t[   1] fmi2DoStep\n\nThe Function Table\n";
        let (exports, imports) = pe_exports_imports(text);
        assert_eq!(exports, ["fmi2CancelStep", "fmi2DoStep"].iter().map(|s| s.to_string()).collect());
        assert_eq!(imports, ["KERNEL32.dll", "libgcc_s_seh-1.dll"]);
        assert!(!symbol_set_text(&exports).0);
        let fmi2_only: BTreeSet<String> = FMI2_FUNCTIONS.iter().map(|s| s.to_string()).collect();
        assert!(!symbol_set_text(&fmi2_only).0, "the FMI 3.0 functions are missing");
        let all: BTreeSet<String> = FMI2_FUNCTIONS.iter().chain(&FMI3_FUNCTIONS).map(|s| s.to_string()).collect();
        assert!(symbol_set_text(&all).0);
        let mut more = all.clone();
        more.insert("rust_begin_unwind".into());
        assert!(!symbol_set_text(&more).0);
        let h = "Idx Name          Size      VMA               LMA               File off  Algn\n  0 .text         0008a1c8  0000000000001000\n  9 .debug_info   00000010  0\n";
        assert_eq!(pe_sections(h), [".text", ".debug_info"]);
    }

    fn trace(vcr: f64, points: &[[f64; 3]]) -> Trace {
        Trace { critical_velocity: vcr, points: points.to_vec() }
    }

    #[test]
    fn traces_are_parsed_and_compared() {
        let t = parse_trace("# fmu-driver\n# critical_velocity 7.05e0\n# time zeta1 eta1\n0e0 -1e-1 4.4e-1\n1e-2 -1e-1 4.5e-1\n").unwrap();
        assert_eq!((t.critical_velocity, t.points.len(), t.points[1]), (7.05, 2, [0.01, -0.1, 0.45]));
        assert!(parse_trace("# critical_velocity 7\n0 1\n").is_err());
        assert!(parse_trace("# critical_velocity 7\n0 1 NaN\n").is_err());
        assert!(parse_trace("0 1 2\n").is_err());
        // Ramp: v_cr = 5 of 10 puts the onset at half of the stop time (t = 5 here).
        let native = trace(5.0, &[[0.0, 0.0, 0.3], [4.0, 0.0, 0.3], [6.0, 0.0, 0.5], [10.0, 0.0, -0.5]]);
        let same_before = trace(5.0, &[[0.0, 0.0, 0.3], [4.0, 0.0, 0.3 + 1e-12], [6.0, 0.0, 0.2], [10.0, 0.0, -0.5]]);
        assert!(!compare_ramp(&native, &same_before).0, "the extremes of the last 5 s differ by 0.3");
        let phase = trace(5.0, &[[0.0, 0.0, 0.3], [4.0, 0.0, 0.3 + 1e-12], [6.0, 0.0, -0.5], [10.0, 0.0, 0.5]]);
        assert!(compare_ramp(&native, &phase).0);
        let early = trace(5.0, &[[0.0, 0.0, 0.3], [4.0, 0.0, 0.3 + 1e-6], [6.0, 0.0, 0.5], [10.0, 0.0, -0.5]]);
        assert!(!compare_ramp(&native, &early).0);
        assert!(compare_ramp(&native, &native).1.contains("bit-identical"));
        let shorter = trace(5.0, &native.points[..3]);
        assert!(!compare_ramp(&native, &shorter).0 && !compare_flutter(&native, &shorter).0);
        assert!(!compare_flutter(&native, &same_before).0);
        let close = trace(5.0, &[[0.0, 0.0, 0.3], [4.0, 1e-10, 0.3], [6.0, 0.0, 0.5 - 1e-10], [10.0, 0.0, -0.5]]);
        assert!(compare_flutter(&native, &close).0);
    }

    #[test]
    fn the_index_lists_every_variable_and_has_no_links() {
        for variant in Variant::ALL {
            let xml = fmi2::model_description_of(variant, variables::DEFAULT_MODES).unwrap();
            let html = documentation_index(&xml, variant).unwrap();
            let doc = roxmltree::Document::parse(&xml).unwrap();
            for v in doc.descendants().filter(|n| n.has_tag_name("ScalarVariable")) {
                let name = escape(v.attribute("name").unwrap());
                assert!(html.contains(&format!("<code>{name}</code>")), "{variant:?}: {name}");
            }
            for unit in ["1/T", "rad", "deg", "mT"] {
                assert!(html.contains(unit), "{unit}");
            }
            assert!(!html.contains("href") && !html.contains("http"), "link-free");
            let id = variant.model_identifier();
            assert!(html.contains(&format!("binaries/aarch64-linux/{id}.so")) && html.contains("MIT OR Apache-2.0"));
            assert!(html.contains(&format!("Model identifier <code>{id}</code>")));
            assert_eq!(html.contains("<b>MagPipePhysical</b>"), variant == Variant::Physical);
        }
        // MagPipePhysical's page lists its calculated parameters with the parameters.
        let html = documentation_index(&fmi2::model_description_of(Variant::Physical, 3).unwrap(), Variant::Physical).unwrap();
        assert!(html.contains("<code>U_per_v</code>") && html.contains("<code>composite_remanence</code>"));
    }

    #[test]
    fn every_fmu_names_its_libraries_by_its_model_identifier() {
        let names: Vec<String> = FMUS
            .iter()
            .flat_map(|&(variant, fmi3)| PLATFORMS.iter().map(move |p| library_entry(p, variant, fmi3)))
            .map(|(folder, name)| format!("{folder}/{name}"))
            .collect();
        assert_eq!(
            names,
            [
                "linux64/MagPipe.so",
                "win64/MagPipe.dll",
                "aarch64-linux/MagPipe.so",
                "x86_64-linux/MagPipe3.so",
                "x86_64-windows/MagPipe3.dll",
                "aarch64-linux/MagPipe3.so",
                "linux64/MagPipePhysical.so",
                "win64/MagPipePhysical.dll",
                "aarch64-linux/MagPipePhysical.so",
                "x86_64-linux/MagPipePhysical3.so",
                "x86_64-windows/MagPipePhysical3.dll",
                "aarch64-linux/MagPipePhysical3.so",
            ]
        );
        assert!(dist_fmu(Variant::Physical, true).ends_with("dist/MagPipePhysical3.fmu"));
    }
}
