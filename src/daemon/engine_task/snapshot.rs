//! The engine task's reports: the one-line status, the [`Snapshot`] `gyrofix status` and the
//! web page read, and what systemd is told.

use super::*;
use crate::daemon::status::{GyroUnitSnapshot, ReceiverSnapshot};
use crate::engine::lead::LeadMode;

impl EngineTask {
    /// The one-line status: source, correction, uncertainty, GPS age, lines read, rejects, drops.
    pub fn status_line(&self) -> String {
        let mut s = String::new();
        let now = self.clock.utc();
        match catch_unwind(AssertUnwindSafe(|| {
            (
                self.engine.status(self.engine.active().unwrap_or(0)),
                self.engine().stats(),
                self.engine.source_at(now),
                self.engine().known_lag_s(),
            )
        })) {
            Ok((st, stats, source, lag)) => {
                // Nothing unknown reads as a number: `-` for no value yet, `unknown` for a lag
                // or a model parameter not estimated yet.
                let f = |v: Option<f64>, d: usize, none: &str| {
                    v.map_or(none.to_string(), |x| format!("{x:+.d$}"))
                };
                s += &format!(
                    "source={}{} correction={} uncertainty={} gps_age_s={} lag_s={} attitude_latency_s={} ",
                    source.as_str(),
                    if self.uncorrected_now(self.emitting) {
                        " output=UNCORRECTED"
                    } else {
                        ""
                    },
                    f(st.correction, 3, "-"),
                    st.uncertainty.map_or("-".into(), |x| format!("{x:.3}")),
                    self.gps_age_now(st.gps_age_s)
                        .map_or("-".into(), |x| format!("{x:.1}")),
                    lag.map_or("unknown".into(), |x| format!("{x:.3}")),
                    match (st.attitude_latency_s, st.clock_warning) {
                        (Some(l), _) => format!("{l:.3}"),
                        (None, Some(_)) => "not_used_clock_off".into(),
                        (None, None) => "unknown".into(),
                    },
                );
                if st.theta_m.is_none() && st.theta_i.is_none() {
                    s += "model=none_yet ";
                } else {
                    s += &format!(
                        "form={} theta_m={} theta_i={} ",
                        st.form,
                        f(st.theta_m, 2, "unknown"),
                        f(st.theta_i, 2, "unknown"),
                    );
                }
                s += &format!(
                    "gyro_lines={} attitude_lines={} gyro_accepted={} pairs={} accepted={} ignored={} rejected={{",
                    stats.gyro_lines, stats.attitude_lines, stats.gyro_accepted, stats.pairs, stats.pairs_accepted, stats.ignored
                );
                let r: Vec<String> = stats
                    .rejected
                    .iter()
                    .map(|(k, v)| format!("{k}: {v}"))
                    .collect();
                s += &r.join(", ");
                s += "} ";
            }
            Err(_) => s += "engine status unavailable ",
        }
        if self.engine.gyros() > 1 {
            let g = self.engine.active().unwrap_or(0);
            s += &format!(
                "following={} switches={} ",
                self.engine.params().gyros[g].name,
                self.switches
            );
        }
        for (i, name) in self.input_names().iter().enumerate() {
            // The primary lines keep their old keys (`gyro_in`, `attitude_in`).
            let key = match (i, self.engine.gyros()) {
                (0, _) => "gyro".to_string(),
                (i, g) if i == g => "attitude".to_string(),
                _ => name.clone(),
            };
            s += &format!("{key}_in{{{}}} ", self.counters[i].summary());
        }
        for (i, o) in self.outputs.iter().enumerate() {
            s += &format!("out{i}{{{}}} ", o.queue.counters.summary());
        }
        if let Some(r) = &self.rawlog {
            let c = &r.counters;
            s += &format!(
                "rawlog{{written={} dropped={}",
                c.written.load(Relaxed),
                c.dropped.load(Relaxed)
            );
            if let Some(a) = c.available() {
                s += &format!(" free_gb={:.1}", a as f64 / 1e9);
            }
            if let Some(l) = c.left() {
                s += &format!(" days_left={:.1}", l.as_secs_f64() / 86_400.0);
            }
            s += "} ";
        }
        s += &format!("engine_panics={}", self.panics.load(Relaxed));
        s
    }

    /// Publishes a fresh [`Snapshot`] (when there is a status socket).
    pub(super) fn publish(&mut self, emitting: bool) {
        self.dirty = false;
        self.emitting = emitting;
        if self.status_tx.is_none() {
            return;
        }
        let snap = self.snapshot(emitting);
        if let Some(tx) = &self.status_tx {
            tx.send_replace(Arc::new(snap));
        }
    }

    /// What `gyrofix status` shows, now.
    pub fn snapshot(&self, emitting: bool) -> Snapshot {
        let now = self.clock.utc();
        let engine = catch_unwind(AssertUnwindSafe(|| {
            (
                self.engine.status(self.engine.active().unwrap_or(0)),
                self.engine().stats(),
            )
        }))
        .ok();
        let owned = |m: &std::collections::BTreeMap<&'static str, u64>| {
            m.iter().map(|(k, v)| (k.to_string(), *v)).collect()
        };
        let mut snap = Snapshot {
            version: env!("CARGO_PKG_VERSION").to_string(),
            at: iso_string(now),
            uptime_s: self.started.elapsed().as_secs_f64(),
            emitting,
            source: "none".into(),
            engine_panics: self.panics.load(Relaxed),
            ..Snapshot::default()
        };
        let empty = crate::engine::Stats::default();
        let stats = engine.as_ref().map_or(&empty, |e| &e.1);
        if let Some((st, _)) = &engine {
            snap.source = self.source_now().unwrap_or(st.source).as_str().into();
            snap.uncorrected = self.uncorrected_now(emitting);
            snap.correction = st.correction;
            snap.uncertainty = st.uncertainty;
            snap.gps_age_s = self.gps_age_now(st.gps_age_s);
            snap.lag_s = catch_unwind(AssertUnwindSafe(|| self.engine().known_lag_s()))
                .ok()
                .flatten();
            snap.attitude_latency_s = st.attitude_latency_s;
            snap.attitude_latency_from = st.attitude_latency_from.map(|f| f.as_str().into());
            snap.clock_warning = st.clock_warning.map(|w| w.words());
            snap.lead = crate::daemon::status::LeadSnapshot {
                mode: match st.lead_mode {
                    LeadMode::Auto => "auto".into(),
                    LeadMode::Off => "off".into(),
                    LeadMode::Fixed(s) => format!("{s}s"),
                },
                on: st.lead_on,
                behind_real_time_s: st.behind_real_time_s,
                rms_with_deg: st.lead_scores.map(|s| s.0),
                rms_without_deg: st.lead_scores.map(|s| s.1),
            };
            snap.model = ModelSnapshot {
                form: st.form.into(),
                theta_m: st.theta_m,
                theta_i: st.theta_i,
                fitted_at: st.fitted_at.map(iso_string),
            };
        }
        let units = self.unit_stats();
        for (i, name) in self.input_names().into_iter().enumerate() {
            if self.ports[i].is_empty() {
                continue;
            }
            let c = &self.counters[i];
            let (lines, rejected) = match &units {
                Some(u) => (u[i].0, &u[i].1),
                None => (0, &empty.gyro_rejected),
            };
            snap.inputs.push(InputSnapshot {
                name,
                port: self.ports[i].clone(),
                state: c.line_state().as_str().into(),
                opens: c.opens.load(Relaxed),
                bytes: c.bytes.load(Relaxed),
                lines,
                rejected: owned(rejected),
                garbage_bytes: c.garbage_bytes.load(Relaxed),
                overlong: c.overlong.load(Relaxed),
                bad_bytes: c.bad_bytes.load(Relaxed),
                partial: c.partial.load(Relaxed),
                dropped: c.dropped.load(Relaxed),
                not_allowed: c.not_allowed.load(Relaxed),
                oversize: c.oversize.load(Relaxed),
                bad_tag: c.bad_tag.load(Relaxed),
                over_rate: c.over_rate.load(Relaxed),
            });
        }
        snap.outputs = self
            .outputs
            .iter()
            .map(|o| {
                let c = &o.queue.counters;
                OutputSnapshot {
                    name: o.name.clone(),
                    state: c.output_state().as_str().into(),
                    written: c.written.load(Relaxed),
                    dropped_full: c.dropped_full.load(Relaxed),
                    dropped_stale: c.dropped_stale.load(Relaxed),
                    dropped_line: c.dropped_line.load(Relaxed),
                    line_use: match c.line_use_permille.load(Relaxed) {
                        LINE_USE_NONE => None,
                        p => Some(p as f64 / 1000.0),
                    },
                    errors: c.errors.load(Relaxed),
                }
            })
            .collect();
        self.units_into(&mut snap, now);
        snap.engine = EngineSnapshot {
            gyro_lines: stats.gyro_lines,
            gyro_accepted: stats.gyro_accepted,
            attitude_lines: stats.attitude_lines,
            attitude_records: stats.attitude_records,
            pairs: stats.pairs,
            accepted: stats.pairs_accepted,
            ignored: stats.ignored,
            rejected: owned(&stats.rejected),
        };
        snap.rawlog = self.rawlog.as_ref().map(|r| RawLogSnapshot {
            written: r.counters.written.load(Relaxed),
            dropped: r.counters.dropped.load(Relaxed),
            available: r.counters.available(),
            left_s: r.counters.left().map(|l| l.as_secs()),
        });
        snap
    }

    /// Every input's name: the gyros, then the attitude receivers.
    pub(super) fn input_names(&self) -> Vec<String> {
        let p = self.engine.params();
        p.gyros
            .iter()
            .map(|u| u.name.clone())
            .chain(p.receivers.iter().map(|u| u.name.clone()))
            .collect()
    }

    /// Each input's lines and rejects, as the engines of its row (a gyro) or column (a
    /// receiver) counted them: every engine of a row sees the same gyro lines.
    fn unit_stats(&self) -> Option<Vec<(u64, std::collections::BTreeMap<&'static str, u64>)>> {
        catch_unwind(AssertUnwindSafe(|| {
            let f = &self.engine;
            let gyros = (0..f.gyros()).map(|g| {
                let s = f.engine(g, 0).stats();
                (s.gyro_lines, s.gyro_rejected)
            });
            let receivers = (0..f.receivers()).map(|r| {
                let s = f.engine(0, r).stats();
                (s.attitude_lines, s.attitude_rejected)
            });
            gyros.chain(receivers).collect()
        }))
        .ok()
    }

    /// Each gyro's and receiver's part in the output: which gyro is followed, each one's health
    /// and correction, each receiver's offset from the primary.
    fn units_into(&self, snap: &mut Snapshot, now: Micros) {
        let f = &self.engine;
        let p = f.params();
        let active = f.active();
        snap.following = active.map(|g| p.gyros[g].name.clone());
        snap.switches = self.switches;
        snap.last_switch = self.last_switch.clone();
        let Ok(units) = catch_unwind(AssertUnwindSafe(|| {
            let gyros: Vec<GyroUnitSnapshot> = (0..f.gyros())
                .map(|g| {
                    let r = f.chosen(g);
                    let st = f.status(g);
                    GyroUnitSnapshot {
                        name: p.gyros[g].name.clone(),
                        healthy: f.healthy(g, now),
                        followed: active == Some(g),
                        source: f.engine(g, r).source_at(now).as_str().into(),
                        correction: st.correction,
                        uncertainty: st.uncertainty,
                        receiver: p.receivers[r].name.clone(),
                    }
                })
                .collect();
            let g = active.unwrap_or(0);
            let receivers: Vec<ReceiverSnapshot> = (0..f.receivers())
                .map(|r| ReceiverSnapshot {
                    name: p.receivers[r].name.clone(),
                    // Every engine of a column sees the receiver's lines: the same latency.
                    latency_s: f.engine(g, r).attitude_latency_s(),
                    clock_off: f.engine(g, r).status().clock_warning.is_some(),
                    good: f.engine(g, r).source_at(now) == Source::Gps,
                    in_use: f.chosen(g) == r,
                    // The fleet keeps `primary − receiver` in correction terms: the receiver
                    // reads that much more than the primary.
                    offset_deg: if r == 0 {
                        Some(0.0)
                    } else {
                        f.offset(r).known().map(|o| -o)
                    },
                })
                .collect();
            (gyros, receivers)
        })) else {
            return;
        };
        (snap.gyros, snap.receivers) = units;
    }

    /// The engine's GPS age is as of its last event: the time since is added, so the age keeps
    /// growing when every line has gone quiet.
    pub(super) fn gps_age_now(&self, engine_age: Option<f64>) -> Option<f64> {
        let since = self
            .last_t
            .map_or(0.0, |t| (self.clock.utc() - t).max(0) as f64 * 1e-6);
        engine_age.map(|a| a + since)
    }

    /// The periodic status, to the journal and to systemd (`systemctl status`). Both say when
    /// no heading goes out: the engine's last correction alone would read as a healthy daemon.
    pub fn log_status(&self, emitting: bool) {
        let line = self.status_line();
        info!(emitting, "status: {line}");
        self.notifier.status(&self.notify_status(emitting));
    }

    /// The short status for `systemctl status`.
    pub(super) fn notify_status(&self, emitting: bool) -> String {
        let now = self.clock.utc();
        match catch_unwind(AssertUnwindSafe(|| {
            (
                self.engine.status(self.engine.active().unwrap_or(0)),
                self.engine.source_at(now),
            )
        })) {
            Ok((st, source)) => format!(
                "{}{} correction {} ±{}, GPS {} ago; gyro {} attitude {} sentences",
                if !emitting {
                    "NOT EMITTING (no fresh gyro heading); last: "
                } else if self.uncorrected_now(emitting) {
                    "emitting UNCORRECTED (pass-through): "
                } else {
                    ""
                },
                source.as_str(),
                st.correction.map_or("-".into(), |x| format!("{x:+.2}°")),
                st.uncertainty.map_or("-".into(), |x| format!("{x:.2}°")),
                self.gps_age_now(st.gps_age_s)
                    .map_or("never".into(), |x| format!("{x:.0} s")),
                self.counters[0].sentences.load(Relaxed),
                self.counters[self.engine.gyros()].sentences.load(Relaxed)
            ),
            Err(_) => "engine status unavailable".into(),
        }
    }
}
