//! The daemon's start-up, told in its own words.

use super::restore::restored_words;
use super::*;
use crate::engine::model::{ErrorModel, Form};
use crate::engine::{Anchor, EngineState, Source, STATE_VERSION};

fn saved(at: crate::time::Micros) -> EngineState {
    EngineState {
        version: STATE_VERSION,
        saved_at: at,
        anchor: Some(Anchor {
            correction: 0.0118,
            heading: 100.0,
            source: Source::Gps,
            gps_time: at - 1_000_000,
            data_weight: 1.0,
            gps_sigma: 0.05,
        }),
        model: Some(ErrorModel {
            form: Form::Cos,
            theta_m: 0.62,
            theta_i: -0.91,
        }),
        lag_s: Some(0.25),
        fits: Vec::new(),
        settle_s: None,
        sigma_calibration: None,
    }
}

/// The start-up line gives the correction and the model as the file holds them, in
/// degrees (the engine's own status has no correction before the first gyro sentence, and
/// read `correction=None` as if the saved one were lost), and says when the engine will
/// not use them.
#[test]
fn the_restored_state_is_told_in_degrees_and_what_becomes_of_it() {
    let cfg = Config::default();
    let now = 1_800_000_000_000_000;
    let w = restored_words(&cfg, &saved(now - 60_000_000), now);
    for want in [
        "state restored: correction +0.012° ± 0.050°",
        "model cos Θm +0.620° Θi -0.910°",
        "lag 0.250 s",
        "used until GPS is back",
    ] {
        assert!(w.contains(want), "{want:?} not in {w}");
    }
    assert!(!w.contains("None"), "{w}");
    // Down for an hour: longer than restart_gap, and the words say what that means.
    let w = restored_words(&cfg, &saved(now - 3_600_000_000), now);
    assert!(
        w.contains("the saved model is not used until refitted"),
        "{w}"
    );
    let empty = EngineState {
        anchor: None,
        model: None,
        ..saved(now)
    };
    let w = restored_words(&cfg, &empty, now);
    assert!(w.contains("no correction saved, model none yet"), "{w}");
    assert!(!w.contains("calibration"), "{w}");
    // An earlier version's σ calibration: read as the prior, and said so.
    let earlier = "gaps = 90\nxx = [[1.0, 0.0], [0.0, 1.0]]\nxy = [0.0, 0.0]\nyy = 1.0\n";
    let older = EngineState {
        sigma_calibration: Some(toml::from_str(earlier).unwrap()),
        ..saved(now - 60_000_000)
    };
    let w = restored_words(&cfg, &older, now);
    assert!(
        w.contains("an earlier version's: relearnt from the gaps"),
        "{w}"
    );
}
