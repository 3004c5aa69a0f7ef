//! Bad networks and bad stimuli are errors that say what is wrong.

use spikelane_engine::*;

fn paper_like(w1: Vec<f32>, b1: Vec<f32>, lif: LifParams) -> Result<Network, BuildError> {
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 5, InputKind::Real);
    let h = b.population("lif", 24, lif);
    b.projection("fc1", Source::Input(x), h, w1, b1);
    b.readout(
        "fc2",
        h,
        ReadoutKind::SpikeRate,
        vec![0.1; 72],
        vec![0.0; 3],
    );
    b.build()
}

#[test]
fn shape_errors_name_the_projection_and_shape() {
    let err = paper_like(vec![0.1; 119], vec![0.0; 24], LifParams::default()).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("fc1") && msg.contains("119") && msg.contains("120") && msg.contains("24 x 5"),
        "{msg}"
    );
    let err = paper_like(vec![0.1; 120], vec![0.0; 23], LifParams::default()).unwrap_err();
    assert!(
        matches!(
            err,
            BuildError::Shape {
                what: "bias",
                got: 23,
                expected: 24,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn non_finite_weights_are_located() {
    let mut w = vec![0.1; 120];
    w[7] = f32::NAN;
    let msg = paper_like(w, vec![0.0; 24], LifParams::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("fc1") && msg.contains("[1][2]") && msg.contains("NaN"),
        "{msg}"
    );
    let mut bias = vec![0.0; 24];
    bias[3] = f32::INFINITY;
    let msg = paper_like(vec![0.1; 120], bias, LifParams::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("bias") && msg.contains("[3]"), "{msg}");
}

#[test]
fn parameters_out_of_range() {
    for (beta, theta, field) in [
        (1.5, 1.0, "beta"),
        (-0.1, 1.0, "beta"),
        (f32::NAN, 1.0, "beta"),
        (0.9, 0.0, "threshold"),
        (0.9, f32::INFINITY, "threshold"),
    ] {
        let msg = paper_like(vec![0.1; 120], vec![0.0; 24], LifParams::new(beta, theta))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("lif") && msg.contains(field), "{msg}");
    }
}

#[test]
fn structural_errors() {
    let mut b = NetworkBuilder::new();
    let x = b.input("x", 2, InputKind::Real);
    let h = b.population("h", 2, LifParams::default());
    b.projection("p", Source::Input(x), h, vec![0.0; 4], vec![0.0; 2]);
    assert_eq!(b.clone().build().unwrap_err(), BuildError::NoReadout);
    let mut recurrent = b.clone();
    recurrent.projection("rec", Source::Population(h), h, vec![0.0; 4], vec![0.0; 2]);
    recurrent.readout("out", h, ReadoutKind::SpikeRate, vec![0.0; 2], vec![0.0]);
    assert!(matches!(
        recurrent.build().unwrap_err(),
        BuildError::NotFeedForward { .. }
    ));
    let mut dup = b.clone();
    dup.readout("h", h, ReadoutKind::SpikeRate, vec![0.0; 2], vec![0.0]);
    assert_eq!(
        dup.build().unwrap_err(),
        BuildError::DuplicateName("h".into())
    );
    let mut unknown = b.clone();
    unknown.projection(
        "q",
        Source::Input(InputId(9)),
        h,
        vec![0.0; 4],
        vec![0.0; 2],
    );
    unknown.readout("out", h, ReadoutKind::SpikeRate, vec![0.0; 2], vec![0.0]);
    assert!(
        unknown
            .build()
            .unwrap_err()
            .to_string()
            .contains("unknown input group #9")
    );
    let mut empty = NetworkBuilder::new();
    let e = empty.population("e", 0, LifParams::default());
    empty.readout("out", e, ReadoutKind::SpikeRate, vec![], vec![0.0]);
    assert!(matches!(
        empty.build().unwrap_err(),
        BuildError::EmptyLayer { .. }
    ));
}

#[test]
fn fixed_point_limits() {
    assert!(Fixed::new(31).is_err());
    let net = paper_like(vec![0.1; 120], vec![0.0; 24], LifParams::new(0.9, 0.01)).unwrap();
    let msg = DenseExecutor::new(&net, Fixed::new(4).unwrap())
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("threshold") && msg.contains("lif"), "{msg}");
    let net = paper_like(vec![1e6; 120], vec![0.0; 24], LifParams::default()).unwrap();
    let msg = EventExecutor::new(&net, Fixed::new(16).unwrap())
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("overflow"), "{msg}");
}

#[test]
fn stimulus_errors() {
    let mut s = Stimulus::new(4);
    assert!(matches!(
        s.set(4, InputId(0), 0, 1.0),
        Err(StimulusError::StepOutOfRange { .. })
    ));
    assert!(matches!(
        s.set(0, InputId(0), 0, f32::NAN),
        Err(StimulusError::NonFinite { .. })
    ));
    s.set(1, InputId(0), 2, 1.0).unwrap();
    assert!(matches!(
        s.set(1, InputId(0), 2, 2.0),
        Err(StimulusError::OutOfOrder { .. })
    ));
    assert!(matches!(
        s.set(0, InputId(0), 3, 2.0),
        Err(StimulusError::OutOfOrder { .. })
    ));
    assert!(matches!(
        s.push_frames(InputId(0), 5, &[0.0; 19], FrameEvents::EveryStep),
        Err(StimulusError::FrameShape { .. })
    ));
}

#[test]
fn run_errors() {
    let net = paper_like(vec![0.1; 120], vec![0.0; 24], LifParams::default()).unwrap();
    let mut dense = DenseExecutor::new(&net, Float).unwrap();
    let mut event = EventExecutor::new(&net, Float).unwrap();
    let mut s = Stimulus::new(12);
    s.set(0, InputId(0), 5, 1.0).unwrap();
    let err = event.run(&s).unwrap_err();
    assert!(
        err.to_string().contains("index 5") && err.to_string().contains("size 5"),
        "{err}"
    );
    assert_eq!(dense.run(&s).unwrap_err(), err);
    let mut s = Stimulus::new(12);
    s.spike(0, InputId(0), 1).unwrap();
    assert!(matches!(
        dense.run(&s).unwrap_err(),
        RunError::KindMismatch { .. }
    ));
    let mut s = Stimulus::new(12);
    s.set(0, InputId(1), 0, 1.0).unwrap();
    assert!(matches!(
        event.run(&s).unwrap_err(),
        RunError::UnknownGroup { .. }
    ));
    assert_eq!(event.run(&Stimulus::new(0)).unwrap_err(), RunError::NoSteps);
    assert!(matches!(
        dense.run_frames(12, &[0.0; 59]).unwrap_err(),
        RunError::FrameShape { .. }
    ));
}

#[test]
fn recurrent_synaptic_and_multi_term_networks_are_validated() {
    let base = |alpha: f32| {
        let mut b = NetworkBuilder::new();
        let x = b.input("x", 2, InputKind::Real);
        let h = b.synaptic_population("h", 2, LifParams::default(), alpha);
        b.projection("p", Source::Input(x), h, vec![0.0; 4], vec![0.0; 2]);
        b.recurrent_projection("rec", h, h, vec![0.0; 4], vec![0.0; 2]);
        b.readout("out", h, ReadoutKind::SpikeRate, vec![0.0; 2], vec![0.0]);
        (b, h)
    };
    let (b, h) = base(0.8);
    let net = b.clone().build().unwrap();
    assert!(net.projections()[1].delayed);
    let msg = base(1.5).0.build().unwrap_err().to_string();
    assert!(msg.contains("'h'") && msg.contains("alpha"), "{msg}");
    let mut wrong_term = b.clone();
    wrong_term.readout_term(h, ReadoutKind::MembraneMean, vec![0.0; 3]);
    let msg = wrong_term.build().unwrap_err().to_string();
    assert!(msg.contains("weights of 'out' has 3 values"), "{msg}");
    // Only a deserialised network can hold a delayed projection from an input group.
    let text = ron::to_string(&net).unwrap();
    assert!(text.contains("delayed:false"), "{text}");
    let bad: Network = ron::from_str(&text.replacen("delayed:false", "delayed:true", 1)).unwrap();
    assert_eq!(
        bad.validate().unwrap_err(),
        BuildError::DelayedInput {
            projection: "p".into()
        }
    );
}
