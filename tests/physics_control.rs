//! The state-space model for control against finite differences of the nonlinear model.

use std::f64::consts::PI;

use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};

/// B (inputs v, P, alpha), E (dv/dtau) and C (outputs zeta1, eta1, theta1) equal central finite
/// differences (step 1e-6) of the nonlinear acceleration and tip kinematics to a relative 1e-6.
#[test]
fn state_space_matches_finite_differences() {
    for (s, v, p, alpha) in [(1u32, 4.0, 10.0, PI / 3.0), (2, 6.0, 12.0, 2.0), (1, 0.0, 3.0, 2.5)] {
        let mut m = Model::new(Params { segments: s, ..Params::PAPER }, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
        let loads = Loads::steady(v, p, alpha);
        let q = m.static_equilibrium(&loads, None).unwrap().q;
        let ss = m.state_space(&q, &loads).unwrap();
        let n = q.len();
        let zero = vec![0.0; n];
        let h = 1e-6;
        let acc = |m: &mut Model, l: Loads| {
            let mut a = vec![0.0; n];
            m.acceleration(&q, &zero, &l, &mut a).unwrap();
            a
        };
        let perturb: [fn(Loads, f64) -> Loads; 4] = [
            |l, h| Loads { v: l.v + h, ..l },
            |l, h| Loads { p: l.p + h, ..l },
            |l, h| Loads { alpha: l.alpha + h, ..l },
            |l, h| Loads { v_rate: l.v_rate + h, ..l },
        ];
        let scale = ss.b.amax().max(ss.e.amax());
        for (col, f) in perturb.iter().enumerate() {
            let (ap, am) = (acc(&mut m, f(loads, h)), acc(&mut m, f(loads, -h)));
            for i in 0..n {
                let fd = (ap[i] - am[i]) / (2.0 * h);
                let an = if col < 3 { ss.b[(n + i, col)] } else { ss.e[n + i] };
                assert!((fd - an).abs() < 1e-6 * scale, "S={s} input {col} row {i}: fd {fd} vs {an}");
            }
            for i in 0..n {
                let an = if col < 3 { ss.b[(i, col)] } else { ss.e[i] };
                assert_eq!(an, 0.0, "q rows of B are zero");
            }
        }
        for j in 0..n {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let (tp, tm) = (m.tip_displacement(&qp).unwrap(), m.tip_displacement(&qm).unwrap());
            let fd = [(tp.zeta1 - tm.zeta1) / (2.0 * h), (tp.eta1 - tm.eta1) / (2.0 * h), (tp.theta1 - tm.theta1) / (2.0 * h)];
            for (i, d) in fd.iter().enumerate() {
                assert!((d - ss.c[(i, j)]).abs() < 1e-7, "C[{i}][{j}]: fd {d} vs {}", ss.c[(i, j)]);
            }
        }
        assert!(ss.d.iter().all(|x| *x == 0.0));
        let tip = m.tip_displacement(&q).unwrap();
        assert_eq!(ss.y_s, vec![tip.zeta1, tip.eta1, tip.theta1]);
    }
}
