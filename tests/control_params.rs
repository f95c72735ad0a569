//! Every validation rule of the law parameters refuses its value with an error naming the
//! parameter.

use nalgebra::SVector;
use ndscd::control::{ChainInput, LawKind, LawParams, ParamError, StrictFeedbackLaw};

fn refused(p: LawParams) -> String {
    p.validate().expect_err("must be refused").to_string()
}

#[test]
fn defaults_are_valid_for_the_position_loop() {
    LawParams::default().validate_for(2, 3).unwrap();
}

#[test]
fn each_rule_names_its_parameter() {
    let d = LawParams::default;
    let cases: Vec<(LawParams, &str)> = vec![
        (LawParams { tau_s: 0.0, ..d() }, "`tau_s`"),
        (LawParams { tau_s: -0.1, ..d() }, "`tau_s`"),
        (
            LawParams {
                tau_s: f64::NAN,
                ..d()
            },
            "`tau_s`",
        ),
        (
            LawParams {
                tau_s: f64::INFINITY,
                ..d()
            },
            "`tau_s`",
        ),
        (LawParams { gamma: 0.0, ..d() }, "`gamma`"),
        (LawParams { k_sw: -1.0, ..d() }, "`k_sw`"),
        (LawParams { eta: 0.0, ..d() }, "`eta`"),
        (LawParams { phi: 0.0, ..d() }, "`phi`"),
        (
            LawParams {
                integral_limit: 0.0,
                ..d()
            },
            "`integral_limit`",
        ),
        (
            LawParams {
                integral_limit: f64::NAN,
                ..d()
            },
            "`integral_limit`",
        ),
        (
            LawParams {
                k: vec![1.0, 0.0],
                ..d()
            },
            "`k[1]`",
        ),
        (
            LawParams {
                k: vec![-1.0],
                ..d()
            },
            "`k[0]`",
        ),
        (LawParams { k: vec![], ..d() }, "`k`"),
        (
            LawParams {
                u_max: vec![1.0, 1.0, 0.0],
                ..d()
            },
            "`u_max[2]`",
        ),
        (
            LawParams {
                u_max: vec![],
                ..d()
            },
            "`u_max`",
        ),
        (LawParams { p: 4, q: 3, ..d() }, "`p`"),
        (LawParams { p: 5, q: 2, ..d() }, "`q`"),
        (LawParams { p: 0, q: 3, ..d() }, "`p`"),
        (LawParams { p: 3, q: 5, ..d() }, "`p/q`"), // p/q < 1
        (LawParams { p: 7, q: 7, ..d() }, "`p/q`"), // p/q = 1
        (LawParams { p: 7, q: 3, ..d() }, "`p/q`"), // p/q > 2
    ];
    for (p, name) in cases {
        let msg = refused(p.clone());
        assert!(msg.contains(name), "{name} not named in: {msg}");
        assert!(msg.contains("must"), "rule not stated in: {msg}");
    }
    // Infinity is an allowed "no limit" for the limits (documented), not for gains.
    LawParams {
        u_max: vec![f64::INFINITY],
        integral_limit: f64::INFINITY,
        ..d()
    }
    .validate()
    .unwrap();
}

#[test]
fn list_lengths_are_checked_against_the_chain() {
    let p = LawParams {
        k: vec![1.0, 2.0, 3.0],
        ..LawParams::default()
    };
    let e = StrictFeedbackLaw::<2, 3>::new(LawKind::Dsc, p).unwrap_err();
    assert!(
        matches!(
            e,
            ParamError::Length {
                param: "k",
                expected: 2,
                got: 3
            }
        ),
        "{e}"
    );
    let p = LawParams {
        u_max: vec![1.0, 2.0],
        ..LawParams::default()
    };
    let e = StrictFeedbackLaw::<2, 3>::new(LawKind::Dsc, p).unwrap_err();
    assert!(e.to_string().contains("`u_max`"), "{e}");
    StrictFeedbackLaw::<3, 1>::new(
        LawKind::Dsc,
        LawParams {
            k: vec![1.0],
            u_max: vec![5.0],
            ..LawParams::default()
        },
    )
    .unwrap();
}

#[test]
fn refused_set_params_leaves_the_law_unchanged() {
    let mut law = StrictFeedbackLaw::<2, 1>::new(
        LawKind::Ndsc,
        LawParams {
            u_max: vec![10.0],
            ..LawParams::default()
        },
    )
    .unwrap();
    let input = ChainInput::<2, 1> {
        x: [SVector::from([1.0]), SVector::from([0.0])],
        f: [SVector::zeros(); 2],
        xd: SVector::zeros(),
        xd_dot: SVector::zeros(),
        xd_ddot: SVector::zeros(),
        bsc_phi_dot: None,
    };
    for _ in 0..10 {
        law.step(&input, 0.01);
    }
    let before = (law.params().clone(), *law.internals());
    let bad = LawParams {
        gamma: -1.0,
        ..law.params().clone()
    };
    let e = law.set_params(bad).unwrap_err();
    assert!(e.to_string().contains("`gamma`"));
    assert_eq!(law.params(), &before.0);
    assert_eq!(law.internals(), &before.1);
    // The next step is the same as on an untouched twin.
    let mut twin = law.clone();
    assert_eq!(law.step(&input, 0.01), twin.step(&input, 0.01));
}

#[test]
fn kinds_parse() {
    assert_eq!("NDSC".parse::<LawKind>().unwrap(), LawKind::Ndsc);
    assert_eq!("dsc".parse::<LawKind>().unwrap(), LawKind::Dsc);
    assert_eq!("bsc".parse::<LawKind>().unwrap(), LawKind::Bsc);
    assert!("pid"
        .parse::<LawKind>()
        .unwrap_err()
        .to_string()
        .contains("pid"));
}
