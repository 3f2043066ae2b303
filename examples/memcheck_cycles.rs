//! Instance life cycles through the exported C functions, for `cargo xtask memcheck` (valgrind
//! memcheck) and tests/fmu_memcheck.rs: `cycles` times instantiate, setup, initialise, one step,
//! an FMU state taken, serialized, deserialized, restored and freed, free; then one 100-step
//! run. Outside valgrind it also checks that memory stays constant: VmRSS at the last cycle is
//! within `--rss-bound-kib` (default 512) of VmRSS at cycle `cycles / 10`.
//!
//! Usage: memcheck_cycles [CYCLES (default 1000)] [--rss-bound-kib K]

use std::ffi::CString;
use std::process::ExitCode;
use std::ptr;

use magpipe::fmi2::ffi::*;
use magpipe::fmi2::*;
use magpipe::fmu::variables::{vr, GUID};

fn vm_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines().find(|l| l.starts_with("VmRSS:"))?.split_whitespace().nth(1)?.parse().ok()
}

fn under_valgrind() -> bool {
    std::env::var("LD_PRELOAD").is_ok_and(|p| p.contains("vgpreload"))
}

fn ok(what: &str, s: fmi2Status) -> Result<(), String> {
    if s == fmi2Status_fmi2OK {
        Ok(())
    } else {
        Err(format!("{what} returned {s}"))
    }
}

/// One instance life cycle; `steps` steps of 0.01 s. Returns eta1 at the end.
fn cycle(steps: usize) -> Result<f64, String> {
    let name = CString::new("memcheck").unwrap();
    let guid = CString::new(GUID).unwrap();
    unsafe {
        let c = fmi2Instantiate(name.as_ptr(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), ptr::null(), ptr::null(), 0, 0);
        if c.is_null() {
            return Err("fmi2Instantiate returned NULL".into());
        }
        let r = (|| {
            let (vrs, vals) =
                ([vr::V, vr::BA, vr::ALPHA, vr::INITIAL_PERTURBATION], [10.0, 10.0 / 241.358611401, 1.0471975511965976, 1e-2]);
            ok("fmi2SetReal", fmi2SetReal(c, vrs.as_ptr(), vrs.len(), vals.as_ptr()))?;
            ok("fmi2SetupExperiment", fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0))?;
            ok("fmi2EnterInitializationMode", fmi2EnterInitializationMode(c))?;
            ok("fmi2ExitInitializationMode", fmi2ExitInitializationMode(c))?;
            let mut t = 0.0;
            for _ in 0..steps {
                ok("fmi2DoStep", fmi2DoStep(c, t, 0.01, 1))?;
                t += 0.01;
            }
            // FMU state: get, serialize, deserialize, set, free both.
            let mut s: fmi2FMUstate = ptr::null_mut();
            ok("fmi2GetFMUstate", fmi2GetFMUstate(c, &mut s))?;
            let mut n = 0usize;
            ok("fmi2SerializedFMUstateSize", fmi2SerializedFMUstateSize(c, s, &mut n))?;
            let mut buf = vec![0u8; n];
            ok("fmi2SerializeFMUstate", fmi2SerializeFMUstate(c, s, buf.as_mut_ptr() as *mut fmi2Byte, n))?;
            let mut s2: fmi2FMUstate = ptr::null_mut();
            ok("fmi2DeSerializeFMUstate", fmi2DeSerializeFMUstate(c, buf.as_ptr() as *const fmi2Byte, n, &mut s2))?;
            ok("fmi2SetFMUstate", fmi2SetFMUstate(c, s2))?;
            // A corrupt buffer is refused (an error path, with its message, also leak-checked).
            buf[n / 2] ^= 0xff;
            let mut s3: fmi2FMUstate = ptr::null_mut();
            if fmi2DeSerializeFMUstate(c, buf.as_ptr() as *const fmi2Byte, n, &mut s3) != fmi2Status_fmi2Error {
                return Err("a corrupt state was accepted".into());
            }
            ok("fmi2Reset", fmi2Reset(c))?;
            ok("fmi2SetFMUstate (after reset)", fmi2SetFMUstate(c, s))?;
            ok("fmi2FreeFMUstate", fmi2FreeFMUstate(c, &mut s))?;
            ok("fmi2FreeFMUstate", fmi2FreeFMUstate(c, &mut s2))?;
            let outs = [vr::ETA1, vr::CRITICAL_VELOCITY, vr::SHAPE_X_FIRST + 20];
            let mut y = [0.0; 3];
            let st = fmi2GetReal(c, outs.as_ptr(), outs.len(), y.as_mut_ptr());
            if st > fmi2Status_fmi2Warning || y.iter().any(|x| !x.is_finite()) {
                return Err(format!("fmi2GetReal returned {st}: {y:?}"));
            }
            ok("fmi2Terminate", fmi2Terminate(c))?;
            Ok(y[0])
        })();
        fmi2FreeInstance(c);
        r
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut cycles = 1000usize;
    let mut bound = 512u64;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--rss-bound-kib" => bound = it.next().and_then(|s| s.parse().ok()).expect("--rss-bound-kib K"),
            n => cycles = n.parse().expect("usage: memcheck_cycles [CYCLES] [--rss-bound-kib K]"),
        }
    }
    let check_rss = !under_valgrind();
    let mark = (cycles / 10).max(1);
    let (mut rss_mark, mut rss_end) = (0, 0);
    for k in 1..=cycles {
        if let Err(e) = cycle(1) {
            eprintln!("memcheck_cycles: cycle {k}: {e}");
            return ExitCode::FAILURE;
        }
        if k == mark {
            rss_mark = vm_rss_kib().unwrap_or(0);
        }
        if k == cycles {
            rss_end = vm_rss_kib().unwrap_or(0);
        }
    }
    let eta1 = match cycle(100) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("memcheck_cycles: 100-step run: {e}");
            return ExitCode::FAILURE;
        }
    };
    println!("memcheck_cycles: {cycles} cycles + one 100-step run (eta1 = {eta1:.6}); VmRSS {rss_mark} KiB at cycle {mark}, {rss_end} KiB at cycle {cycles}");
    if check_rss && rss_end > rss_mark + bound {
        eprintln!("memcheck_cycles: VmRSS grew by {} KiB from cycle {mark} to {cycles} (bound {bound} KiB)", rss_end - rss_mark);
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
