//! The controllers: the control law, domain errors instead of NaNs, and fixed `n` = runtime `n`.

use lbcs::{Controller, DomainError, DynController, Isa, builtin};

#[test]
fn fixed_and_runtime_n_give_identical_results() {
    let scenario = builtin("paper-rp4").unwrap();
    let fixed = Controller::<4>::new(&scenario).unwrap();
    let dynamic = DynController::new(&scenario).unwrap();
    for (theta, r) in [
        (0.0, [0.7, 0.6, 0.5, 0.4]),
        (0.9, [1.2, 0.3, 2.2, 0.01]),
        (-2.0, [2.4, 2.4, 0.1, 1.0]),
    ] {
        let a = fixed.control(theta, &r).unwrap();
        let b = dynamic.control(theta, &r).unwrap();
        assert_eq!(a.scalars, b.scalars);
        assert_eq!(a.d_r.as_slice(), b.d_r.as_slice());
        assert_eq!(a.v.as_slice(), b.v.as_slice());
        assert_eq!(
            fixed.value(theta, &r).unwrap(),
            dynamic.value(theta, &r).unwrap()
        );
    }
}

#[test]
fn the_control_law_is_a_gradient_flow() {
    let scenario = builtin("paper-rp3").unwrap();
    let controller = Controller::<3>::new(&scenario).unwrap();
    let c = controller.control(0.9, &[1.0, 0.8, 0.6]).unwrap();
    let (mu, phi) = (scenario.gains.mu, &scenario.gains.phi);
    assert_eq!(c.scalars.omega, -mu * c.scalars.d_theta);
    let mut rate = mu * c.scalars.d_theta.powi(2);
    for ((&v, &g), &phi) in c.v.iter().zip(&c.d_r).zip(phi) {
        assert_eq!(v, -phi * g);
        rate += phi * g * g;
    }
    assert!((c.scalars.l_dot + rate).abs() <= 1e-15 * rate);
    assert!(c.scalars.l_dot < 0.0);
}

#[test]
fn every_barrier_crossing_is_an_error_not_a_nan() {
    let scenario = builtin("paper-rp3").unwrap();
    let controller = Controller::<3>::new(&scenario).unwrap();
    assert_eq!(
        controller.control(0.0, &[0.7, 0.0, 0.5]),
        Err(DomainError::Retraction { link: 1, r: 0.0 })
    );
    assert_eq!(
        controller.control(0.0, &[0.7, 0.6, 2.5]),
        Err(DomainError::Extension {
            link: 2,
            r: 2.5,
            r_max: 2.5
        })
    );
    assert!(matches!(
        controller.control(0.0, &[0.7, f64::NAN, 0.5]),
        Err(DomainError::Retraction { link: 1, .. })
    ));
    assert_eq!(
        controller.control(f64::INFINITY, &[0.7, 0.6, 0.5]),
        Err(DomainError::Angle {
            theta: f64::INFINITY
        })
    );
    // The obstacle at (5.2, 2.1), radius 0.5, lies on the arm at θ = atan2(2.1, 5.2).
    let theta = 2.1f64.atan2(5.2);
    assert!(matches!(
        controller.control(theta, &[0.7, 0.6, 0.5]),
        Err(DomainError::Obstacle { obstacle: 0, w }) if w <= 0.0
    ));
    assert!(matches!(
        controller.value(theta, &[0.7, 0.6, 0.5]),
        Err(DomainError::Obstacle { obstacle: 0, .. })
    ));

    let dynamic = DynController::new(&scenario).unwrap();
    assert_eq!(
        dynamic.control(0.0, &[0.7, 0.6]).err(),
        Some(DomainError::LinkCount {
            got: 2,
            expected: 3
        })
    );
    // An output buffer of another length is refused too, and left as it was.
    let mut out = dynamic.output();
    out.d_r.pop();
    let before = out.clone();
    assert_eq!(
        dynamic.control_into(0.0, &[0.7, 0.6, 0.5], &mut out),
        Err(DomainError::OutputLength {
            got: 2,
            expected: 3
        })
    );
    assert_eq!(out, before);
    let mut out = dynamic.output();
    out.v.push(0.0);
    assert_eq!(
        dynamic.control_into(0.0, &[0.7, 0.6, 0.5], &mut out),
        Err(DomainError::OutputLength {
            got: 4,
            expected: 3
        })
    );
    // The same above N_MAX, where no fixed controller runs.
    let mut wide = lbcs::builtin("paper-rp3").unwrap();
    wide.arm.r_max = vec![0.15; 40];
    wide.initial.r = vec![0.05; 40];
    (wide.gains.gamma, wide.gains.upsilon, wide.gains.phi) =
        (vec![4e-4; 40], vec![4e-4; 40], vec![2e-4; 40]);
    let wide = DynController::new(&wide).unwrap();
    let mut out = wide.output();
    out.v.pop();
    assert_eq!(
        wide.control_into(0.0, &[0.05; 40], &mut out),
        Err(DomainError::OutputLength {
            got: 39,
            expected: 40
        })
    );
}

#[test]
fn a_controller_needs_the_scenario_s_number_of_links() {
    let scenario = builtin("paper-rp3").unwrap();
    assert_eq!(
        Controller::<4>::new(&scenario).err(),
        Some(lbcs::ScenarioError::WrongLinkCount {
            got: 3,
            expected: 4
        })
    );
}

/// A controller told to use AVX2+FMA runs it exactly when this CPU has both (else the
/// baseline), and a new controller picks it then (unless `LBCS_ISA` or valgrind says otherwise).
#[test]
fn with_isa_falls_back_to_the_baseline_without_the_cpu_features() {
    #[cfg(target_arch = "x86_64")]
    let has_them = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    let has_them = false;
    let want = if has_them {
        Isa::Avx2Fma
    } else {
        Isa::Baseline
    };
    assert_eq!(Isa::Avx2Fma.is_available(), has_them);
    assert!(Isa::Baseline.is_available());
    let controller = Controller::<3>::new(&builtin("paper-rp3").unwrap()).unwrap();
    assert_eq!(controller.clone().with_isa(Isa::Avx2Fma).isa(), want);
    assert_eq!(
        controller.clone().with_isa(Isa::Baseline).isa(),
        Isa::Baseline
    );
    assert_eq!(controller.isa(), Isa::detect());
    let dynamic = DynController::new(&builtin("paper-rp3").unwrap()).unwrap();
    assert_eq!(dynamic.with_isa(Isa::Avx2Fma).isa(), want);
    if std::env::var_os("LBCS_ISA").is_none() && std::env::var_os("LD_PRELOAD").is_none() {
        assert_eq!(Isa::detect(), want);
    }
}

/// `LBCS_ISA=baseline` makes new controllers run the baseline: this test runs itself again, in a
/// child process with the variable set.
#[test]
fn lbcs_isa_baseline_forces_the_baseline() {
    const NAME: &str = "lbcs_isa_baseline_forces_the_baseline";
    if std::env::var_os("LBCS_ISA").is_some_and(|value| value == "baseline") {
        assert_eq!(Isa::detect(), Isa::Baseline);
        let controller = Controller::<3>::new(&builtin("paper-rp3").unwrap()).unwrap();
        assert_eq!(controller.isa(), Isa::Baseline);
        return;
    }
    let child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([NAME, "--exact"])
        .env("LBCS_ISA", "baseline")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&child.stdout);
    assert!(
        child.status.success() && stdout.contains("1 passed"),
        "the child test did not pass: {stdout}{}",
        String::from_utf8_lossy(&child.stderr)
    );
}

/// `Model::check_domain` takes any model, also one no controller accepts: with `r_k,max ≤ 0` no
/// extension is inside, even where `S_k` and `Q_k` are both negative (their product is positive,
/// which is the controllers' one test per link on validated parameters).
#[test]
fn a_link_with_no_travel_admits_no_extension() {
    use lbcs::{Coverage, Globals, Link, Model};
    let links = [
        Link {
            r_max: 1.0,
            gamma: 0.01,
            upsilon: 0.01,
        },
        Link {
            r_max: -1.0,
            gamma: 0.01,
            upsilon: 0.01,
        },
    ];
    let globals = Globals {
        base: 0.5,
        alpha: 0.5,
        a: 1.2,
        b: 1.2,
    };
    let model = Model {
        links: &links,
        globals: &globals,
        obstacles: &[],
        coverage: Coverage::Prismatic,
    };
    assert_eq!(
        model.check_domain(0.0, &[0.5, -0.5]),
        Err(DomainError::Extension {
            link: 1,
            r: -0.5,
            r_max: -1.0
        })
    );
    assert!(model.check_domain(0.0, &[0.5, 0.5]).is_err());
}
