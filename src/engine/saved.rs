//! The saved state: what the engine hands the daemon to keep across a restart (the anchor, the
//! usable model, the estimated lag, the fit history), and how it takes a saved one back,
//! refusing one that does not fit this configuration.

use super::core::Engine;
use super::model::{ErrorModel, Form};
use super::params::ModelForm;
use super::steps::FIT_HISTORY;
use super::{Anchor, EngineState, STATE_VERSION};
use crate::angle::wrap360;
use crate::time::Micros;

impl Engine {
    /// The state to save at `now`.
    pub fn state(&self, now: Micros) -> EngineState {
        EngineState {
            version: STATE_VERSION,
            saved_at: now,
            anchor: self.holdover.anchor(),
            model: self.curve.usable(),
            lag_s: self
                .pairing
                .fixed_lag
                .is_none()
                .then(|| self.pairing.lag.estimate())
                .flatten(),
            fits: self.curve.fits.iter().cloned().collect(),
            settle_s: Some(self.holdover.settling().learnt_s()).filter(|&s| s > 0.0),
            sigma_calibration: Some(*self.holdover.calibration()).filter(|c| c.gaps() > 0),
        }
    }

    /// Restores a saved state; a state that does not fit (version, values out of range) is refused.
    pub fn restore(&mut self, state: &EngineState) -> Result<(), String> {
        if state.version != STATE_VERSION {
            return Err(format!(
                "state version {} (this gyrofix writes {STATE_VERSION})",
                state.version
            ));
        }
        let bound = self.params.correction.max_correction;
        let ok = |v: f64| v.is_finite() && v.abs() <= bound;
        if let Some(a) = &state.anchor {
            if !(ok(a.correction)
                && a.heading.is_finite()
                && (0.0..=1.0).contains(&a.data_weight)
                && a.gps_sigma.is_finite())
            {
                return Err("anchor correction out of range".into());
            }
        }
        if let Some(m) = &state.model {
            if !(ok(m.theta_m) && ok(m.theta_i)) {
                return Err("model parameters out of range".into());
            }
        }
        if let Some(l) = state.lag_s {
            if !(l.is_finite() && l.abs() <= self.params.correction.lag_max_s) {
                return Err("lag out of range".into());
            }
        }
        let settle_max = super::settling::CANDIDATES_S[super::settling::CANDIDATES_S.len() - 1];
        if let Some(s) = state.settle_s {
            if !(s.is_finite() && (0.0..=settle_max).contains(&s)) {
                return Err("settling time constant out of range".into());
            }
        }
        self.holdover.clear_anchor();
        if let Some(a) = state.anchor {
            let heading = wrap360(a.heading);
            self.holdover
                .restore_anchor(Anchor { heading, ..a }, heading.to_radians().sin_cos());
        }
        if let Some(m) = state.model {
            // A form fixed by the configuration wins over a saved one.
            let form = match self.params.correction.model {
                ModelForm::Cos => Form::Cos,
                ModelForm::Sin => Form::Sin,
                ModelForm::Auto => m.form,
            };
            self.curve.latest = Some(ErrorModel { form, ..m });
            self.curve.known = (true, true);
            self.curve.form = form;
        }
        if let Some(l) = state.lag_s {
            if self.pairing.fixed_lag.is_none() {
                self.pairing.lag.seed(l);
            }
        }
        // With `auto` only; learnt again from the turns after the restart.
        if let Some(s) = state.settle_s {
            self.holdover.settling_mut().seed(s);
        }
        if let Some(c) = state.sigma_calibration {
            self.holdover.set_calibration(c);
        }
        self.curve.fits = state
            .fits
            .iter()
            .rev()
            .take(FIT_HISTORY)
            .rev()
            .cloned()
            .collect();
        self.curve.fitted_at = self.curve.fits.back().map(|f| f.at);
        // Only a start from the state: an engine that has seen the gyro measures its own gaps.
        self.clock.restored_at = self.clock.last_gyro_t.is_none().then_some(state.saved_at);
        Ok(())
    }
}

/// `saved_at` in the state file: written as ISO 8601 UTC, read as that or as integer
/// microseconds since the epoch (what the files of earlier versions hold).
pub mod iso_micros {
    use crate::time::{iso_string, parse_iso, Micros};
    use serde::{de, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(t: &Micros, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&iso_string(*t))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Micros, D::Error> {
        struct V;
        impl de::Visitor<'_> for V {
            type Value = Micros;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an ISO 8601 UTC time or integer microseconds since the epoch")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Micros, E> {
                Ok(v)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Micros, E> {
                Micros::try_from(v).map_err(|_| E::custom("saved_at out of range"))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Micros, E> {
                parse_iso(v.as_bytes())
                    .ok_or_else(|| E::custom(format!("saved_at `{v}` is not an ISO 8601 time")))
            }
        }
        d.deserialize_any(V)
    }
}

/// An optional time in the state file, as [`iso_micros`] writes and reads one (with
/// `skip_serializing_if = "Option::is_none"` and `default`, so that absent is `None`).
pub mod iso_option {
    use crate::time::Micros;
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(t: &Option<Micros>, s: S) -> Result<S::Ok, S::Error> {
        match t {
            Some(t) => super::iso_micros::serialize(t, s),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Micros>, D::Error> {
        super::iso_micros::deserialize(d).map(Some)
    }
}
