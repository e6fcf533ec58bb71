//! Says in the journal, once, when an attitude receiver's latency shows the PC's clock off
//! (`engine/latency.rs`: its records arrive before their own time tags, or longer after than
//! any receiver takes), and once when it no longer does. The status says it all the while.

use super::*;

impl EngineTask {
    /// Called every tick: compares each receiver's clock warning with what was said last.
    pub(super) fn watch_clock(&mut self) {
        let f = &self.engine;
        let g = f.active().unwrap_or(0);
        // Every engine of a receiver's column sees its lines: the followed gyro's row will do.
        let Ok(now) = catch_unwind(AssertUnwindSafe(|| {
            (0..f.receivers())
                .map(|r| {
                    let st = f.engine(g, r).status();
                    (st.clock_warning, st.attitude_latency_s)
                })
                .collect::<Vec<_>>()
        })) else {
            return;
        };
        self.clock_off.resize(now.len(), false);
        let names: Vec<String> = f
            .params()
            .receivers
            .iter()
            .map(|u| u.name.clone())
            .collect();
        for (r, (warning, latency)) in now.into_iter().enumerate() {
            let name = names.get(r).map_or("attitude", String::as_str);
            match (warning, self.clock_off[r]) {
                (Some(w), false) => {
                    warn!(
                        receiver = name,
                        measured_s = w.measured_s,
                        from = w.from.as_str(),
                        "{name}: {}",
                        w.words()
                    );
                    self.clock_off[r] = true;
                }
                (None, true) => {
                    info!(
                        receiver = name,
                        latency_s = latency,
                        "{name}: the attitude latency from its time tags is plausible again{}; \
                         the PC's clock no longer looks off",
                        latency.map_or(String::new(), |l| format!(" ({l:.3} s)"))
                    );
                    self.clock_off[r] = false;
                }
                _ => {}
            }
        }
    }
}
