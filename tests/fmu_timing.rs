//! Timings of the FMI layer (run by `cargo xtask bench`, or
//! `cargo test --release --test fmu_timing -- --ignored --nocapture --test-threads=1`):
//!
//! - the FMI layer's own cost per fmi2DoStep, measured with a trivial step (h = 0: the
//!   integrator returns at once), against the same call on the `Simulation` directly;
//! - the 100 tau limit cycle (v = 10, P = 10, alpha = pi/3, N = 3, default settings) at a
//!   communication interval of 0.01 tau, split into the model (Simulation::advance), the
//!   outputs (tip and shape) and the FMU boundary (fmi2DoStep + fmi2GetReal of all outputs).
//!   examples/bench_fmpy.py times the same run through FMPy.

mod fmu_common;

use std::hint::black_box;

use fmu_common::*;
use magpipe::fmu::variables::{start, vr, SHAPE_POINTS};
use magpipe::model::kinematics::ShapeSampler;
use magpipe::simulation::{SimConfig, Simulation};
use magpipe::solver::Method;

const PI: f64 = std::f64::consts::PI;

fn best_of<F: FnMut() -> f64>(runs: usize, mut f: F) -> f64 {
    (0..runs).map(|_| f()).fold(f64::INFINITY, f64::min)
}

/// CPU time of this thread (s): robust against the other jobs on a shared machine.
struct Cpu(f64);

impl Cpu {
    fn now() -> Cpu {
        let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: a valid timespec to fill.
        unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        Cpu(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
    }
    fn elapsed(&self) -> f64 {
        Cpu::now().0 - self.0
    }
}

#[test]
#[ignore = "timing: run with --ignored in release"]
fn fmi_layer_cost_per_trivial_do_step() {
    let n = 1_000_000;
    let mut f = Fmu::new("timing");
    assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA], &[10.0, 10.0 / start::P_PER_BA, PI / 3.0]), OK);
    f.init();
    let c = f.c;
    let fmu = best_of(5, || {
        let t = Cpu::now();
        for _ in 0..n {
            // SAFETY: a live instance; h = 0 at the current time.
            black_box(unsafe { magpipe::fmi2::fmi2DoStep(c, 0.0, 0.0, 0) });
        }
        t.elapsed() / n as f64
    });
    let method = Method::from_settings(start::SOLVER, start::TOLERANCE, start::RK4_STEP).unwrap();
    let mut sim = Simulation::new(SimConfig { method, ..SimConfig::default() }).unwrap();
    sim.set_loads(10.0, 10.0, PI / 3.0, false).unwrap();
    let core = best_of(5, || {
        let t = Cpu::now();
        for _ in 0..n {
            black_box(sim.advance(0.0).unwrap());
        }
        t.elapsed() / n as f64
    });
    // One output read from the cache (after the first read computed them).
    let outs = output_vrs();
    let mut buf = vec![0.0; outs.len()];
    // SAFETY: a live instance and arrays of outs.len() elements.
    let get = |buf: &mut [f64]| unsafe { magpipe::fmi2::fmi2GetReal(c, outs.as_ptr(), outs.len(), buf.as_mut_ptr()) };
    assert_eq!(get(&mut buf), OK);
    let get_cached = best_of(5, || {
        let t = Cpu::now();
        for _ in 0..n / 10 {
            black_box(get(&mut buf));
        }
        t.elapsed() / (n / 10) as f64
    });
    println!(
        "fmi2DoStep(h = 0): {:.0} ns per call; Simulation::advance(0) alone {:.0} ns; FMI layer {:.0} ns",
        fmu * 1e9,
        core * 1e9,
        (fmu - core) * 1e9
    );
    println!("fmi2GetReal of all {} outputs, cached: {:.0} ns per call", outs.len(), get_cached * 1e9);
    assert!(fmu - core < 1e-6, "the FMI layer costs {:.0} ns per fmi2DoStep", (fmu - core) * 1e9);
}

/// One way of running the limit-cycle scene for `steps` communication steps of 0.01 tau.
#[derive(Clone, Copy, Debug)]
enum Variant {
    /// Simulation::advance only.
    Model,
    /// Plus the outputs an importer reads (tip, shape, analysis).
    Outputs,
    /// Through the C API: fmi2DoStep + fmi2GetReal of every output.
    Fmu,
}

fn limit_cycle(variant: Variant, steps: usize) -> f64 {
    let (dtau, t0, ppb) = (0.01, start::T0, start::P_PER_BA);
    let method = Method::from_settings(start::SOLVER, start::TOLERANCE, start::RK4_STEP).unwrap();
    let new_sim = || {
        let mut sim = Simulation::new(SimConfig { method, ..SimConfig::default() }).unwrap();
        sim.set_loads(10.0, 10.0, PI / 3.0, false).unwrap();
        sim.start_at_equilibrium().unwrap();
        let mut q = sim.q().to_vec();
        q[0] += 1e-3;
        let p = sim.p().to_vec();
        sim.set_coordinates(&q, &p).unwrap();
        sim
    };
    match variant {
        Variant::Model => {
            let mut sim = new_sim();
            let t = Cpu::now();
            for _ in 0..steps {
                black_box(sim.advance(dtau).unwrap());
            }
            t.elapsed()
        }
        Variant::Outputs => {
            let mut sim = new_sim();
            let sampler = ShapeSampler::uniform(sim.model(), SHAPE_POINTS);
            let (mut xs, mut ys) = ([0.0; SHAPE_POINTS], [0.0; SHAPE_POINTS]);
            let t = Cpu::now();
            for _ in 0..steps {
                sim.advance(dtau).unwrap();
                black_box(sim.tip().unwrap());
                sim.shape(&sampler, &mut xs, &mut ys).unwrap();
                black_box(sim.analysis().unwrap());
            }
            t.elapsed()
        }
        Variant::Fmu => {
            let outs = output_vrs();
            let mut f = Fmu::new("cycle");
            assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA, vr::INITIAL_PERTURBATION], &[10.0, 10.0 / ppb, PI / 3.0, 1e-3]), OK);
            assert_eq!(f.set_integer(&[vr::INITIAL_STATE], &[1]), OK);
            f.init();
            let mut buf = vec![0.0; outs.len()];
            let h = dtau * t0;
            let t = Cpu::now();
            for k in 0..steps {
                // SAFETY: a live instance and arrays of outs.len() elements.
                unsafe {
                    assert_eq!(magpipe::fmi2::fmi2DoStep(f.c, k as f64 * h, h, 0), OK);
                    assert_eq!(magpipe::fmi2::fmi2GetReal(f.c, outs.as_ptr(), outs.len(), buf.as_mut_ptr()), OK);
                }
            }
            t.elapsed()
        }
    }
}

#[test]
#[ignore = "timing: run with --ignored in release"]
fn limit_cycle_100_tau_model_versus_fmu_boundary() {
    let steps = 10_000;
    let variants = [Variant::Model, Variant::Outputs, Variant::Fmu];
    let mut best = [f64::INFINITY; 3];
    // Round-robin, so that the load of a shared machine hits every variant alike.
    for _ in 0..5 {
        for (b, &v) in best.iter_mut().zip(&variants) {
            *b = b.min(limit_cycle(v, steps));
        }
    }
    let [model, with_outputs, fmu] = best;
    println!("100 tau limit cycle, 10,000 communication steps of 0.01 tau (thread CPU time, best of 5):");
    println!("  model (Simulation::advance):                   {:7.1} ms ({:.1} us per step)", model * 1e3, model / steps as f64 * 1e6);
    println!("  model + outputs (tip, shape, analysis):        {:7.1} ms", with_outputs * 1e3);
    println!("  FMU from Rust (fmi2DoStep + fmi2GetReal x 49): {:7.1} ms", fmu * 1e3);
    println!(
        "  => outputs {:.1} ms, FMU boundary {:.1} ms ({:.2} us per step)",
        (with_outputs - model) * 1e3,
        (fmu - with_outputs) * 1e3,
        (fmu - with_outputs) / steps as f64 * 1e6
    );
}

/// One variant alone (MAGPIPE_TIMING_VARIANT = model | outputs | fmu | trivial_fmu | trivial_core,
/// MAGPIPE_TIMING_STEPS),
/// for instruction counts under `valgrind --tool=callgrind` (repeatable on a loaded machine).
#[test]
#[ignore = "for callgrind"]
fn limit_cycle_variant() {
    let variant = match std::env::var("MAGPIPE_TIMING_VARIANT").as_deref() {
        Ok("outputs") => Variant::Outputs,
        Ok("fmu") => Variant::Fmu,
        _ => Variant::Model,
    };
    let steps = std::env::var("MAGPIPE_TIMING_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(1000);
    if let Ok(which @ ("trivial_fmu" | "trivial_core")) = std::env::var("MAGPIPE_TIMING_VARIANT").as_deref() {
        let mut f = Fmu::new("trivial");
        f.init();
        let mut sim = Simulation::new(SimConfig::default()).unwrap();
        for _ in 0..steps {
            if which == "trivial_fmu" {
                // SAFETY: a live instance; h = 0 at the current time.
                black_box(unsafe { magpipe::fmi2::fmi2DoStep(f.c, 0.0, 0.0, 0) });
            } else {
                black_box(sim.advance(0.0).unwrap());
            }
        }
        return;
    }
    println!("{variant:?}: {steps} steps in {:.1} ms", limit_cycle(variant, steps) * 1e3);
}
