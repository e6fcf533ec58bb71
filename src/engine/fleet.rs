//! Several gyros and attitude receivers on one ship: which gyro the output follows, which
//! receiver each gyro's correction comes from, and the receivers' offsets from the primary.
//! Pure, as the [`Engine`] is: lines with their time in, corrected headings out.
//!
//! **One engine per gyro and receiver.** Gyro `g`'s lines go to every engine of row `g`,
//! receiver `r`'s to every engine of column `r`, so each pair keeps its own lag, curve, steps and
//! saved state, screened with its receiver's own quality gate. A ship with one gyro and one
//! receiver has one engine, fed exactly as before: its output is the [`Engine`]'s, bit for bit.
//!
//! **Which receiver.** A gyro's correction comes from the first receiver, in priority order,
//! whose engine's correction is from the GPS now ([`Engine::source_at`]): its records pass
//! screening now, so a Seapath reporting quality 2 or an Ashtech reacquiring counts as failed,
//! not only a silent one. With none, the receiver used last carries on (its estimator, then
//! its model). A receiver's correction is moved onto the primary's by the offset between them
//! (antenna alignment), learnt while both are good, so a switch does not move the output by it.
//!
//! **Which gyro.** The output follows the first healthy gyro in priority order: healthy is an
//! accepted sentence within `stale_after` of the sentence time. When the one followed fails,
//! the next healthy one takes over on its next sentence; a preferred gyro is returned to only
//! after it has been healthy for `hold`, so a flapping line does not flap the output. Each gyro
//! carries its own correction, so the corrected heading does not jump at a switch.

use super::screen::attitude_heading;
use super::{Corrected, Engine, Input, Params, Source, Status, StepRecord};
use crate::angle::wrap180;
use crate::sentence::{self, HeadingKind, ParseOptions, Reject, Sentence, Talker};
use crate::time::Micros;

/// A receiver whose last record passed screening longer ago than this is not the backup's.
const RECORD_FRESH: Micros = 2_000_000;

/// Offset samples a receiver's mean is held to: about 10 min of a 20 Hz gyro, after which it
/// follows a slow change of the alignment rather than growing ever stiffer.
const OFFSET_MEMORY: f64 = 12_000.0;
/// Receivers (and gyros) a ship may have: the configuration refuses more.
pub const MAX_UNITS: usize = 8;

/// A gyro as the fleet sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct GyroUnit {
    pub name: String,
    pub allow_missing_checksum: bool,
}

/// An attitude receiver as the fleet sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct ReceiverUnit {
    pub name: String,
    pub format: super::params::AttitudeFormat,
    pub allow_missing_checksum: bool,
}

/// What the fleet is made of, and its rules: built from the configuration
/// (`Config::fleet_params`), in priority order.
#[derive(Clone, Debug)]
pub struct FleetParams {
    /// Everything the engines share; each engine takes its gyro's and receiver's own keys.
    pub engine: Params,
    pub gyros: Vec<GyroUnit>,
    pub receivers: Vec<ReceiverUnit>,
    /// A gyro without an accepted sentence this long is not healthy.
    pub stale_after: Micros,
    /// A preferred gyro is returned to after it has been healthy this long.
    pub hold: Micros,
    /// With no gyro healthy, the best receiver's heading goes out, aligned to the primary
    /// (`[policy] backup = "attitude"`).
    pub backup: bool,
}

impl FleetParams {
    /// One gyro and one receiver with the engine's own parameters: the classic ship.
    pub fn single(engine: Params) -> FleetParams {
        FleetParams {
            gyros: vec![GyroUnit {
                name: "gyro".into(),
                allow_missing_checksum: engine.gyro_allow_missing_checksum,
            }],
            receivers: vec![ReceiverUnit {
                name: "attitude".into(),
                format: engine.attitude_format,
                allow_missing_checksum: engine.attitude_allow_missing_checksum,
            }],
            engine,
            stale_after: 2_000_000,
            hold: 60_000_000,
            backup: false,
        }
    }

    /// [`FleetParams::single`] with `engine`'s own parameters: a one-pair fleet for an engine
    /// made elsewhere (restored from a saved state, say) to be put in.
    pub fn single_of(engine: &Engine) -> FleetParams {
        FleetParams::single(engine.params.clone())
    }

    /// The parameters of the engine pairing gyro `g` with receiver `r`.
    pub fn engine_params(&self, g: usize, r: usize) -> Params {
        let mut p = self.engine.clone();
        p.gyro_allow_missing_checksum = self.gyros[g].allow_missing_checksum;
        p.attitude_allow_missing_checksum = self.receivers[r].allow_missing_checksum;
        p.attitude_format = self.receivers[r].format;
        p
    }
}

/// One corrected heading the output carries: which gyro it came from, and through which
/// receiver's engine.
#[derive(Clone, Copy, Debug)]
pub struct FleetOut {
    pub gyro: usize,
    pub receiver: usize,
    pub corrected: Corrected,
}

/// A change of the gyro the output follows, for the journal and the status.
#[derive(Clone, Debug, PartialEq)]
pub struct Switch {
    pub t: Micros,
    /// `None` at the first sentence.
    pub from: Option<usize>,
    pub to: usize,
    pub why: SwitchWhy,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SwitchWhy {
    /// The first healthy gyro.
    Start,
    /// The one followed had no accepted sentence for `stale_after`.
    Failed,
    /// A preferred gyro has been healthy for `hold`.
    Returned,
}

#[derive(Clone, Copy, Debug, Default)]
struct Health {
    last_ok: Option<Micros>,
    healthy_since: Option<Micros>,
}

impl Health {
    fn healthy(&self, t: Micros, stale_after: Micros) -> bool {
        self.last_ok.is_some_and(|l| t - l <= stale_after && l <= t)
    }
}

/// A receiver's offset from the primary, `primary − receiver` in correction terms (what its
/// correction is moved by): a running mean with a bounded memory.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Offset {
    pub mean: f64,
    pub samples: f64,
}

impl Offset {
    fn add(&mut self, x: f64) {
        self.samples = (self.samples + 1.0).min(OFFSET_MEMORY);
        self.mean += (x - self.mean) / self.samples;
    }

    /// Known once it has a few seconds of samples.
    pub fn known(&self) -> Option<f64> {
        (self.samples >= 20.0).then_some(self.mean)
    }
}

/// The state machine of [`module docs`](self).
pub struct Fleet {
    params: FleetParams,
    /// `[g][r]`.
    engines: Vec<Vec<Engine>>,
    health: Vec<Health>,
    active: Option<usize>,
    /// The receiver each gyro's correction came from last.
    chosen: Vec<usize>,
    offsets: Vec<Offset>,
    switches: Vec<Switch>,
    /// Each receiver's last record that passed screening, by the primary gyro's engine.
    last_record: Vec<Option<Micros>>,
    /// The last heading sentence's kind and talker, which a backup heading mirrors.
    last_kind: (HeadingKind, Talker),
    /// Switches made (the start counts one) and when the first was.
    switches_seen: Option<(u32, Micros)>,
}

impl Fleet {
    pub fn new(params: &FleetParams) -> Fleet {
        let (ng, nr) = (params.gyros.len().max(1), params.receivers.len().max(1));
        Fleet {
            engines: (0..ng)
                .map(|g| {
                    (0..nr)
                        .map(|r| Engine::new(&params.engine_params(g, r)))
                        .collect()
                })
                .collect(),
            health: vec![Health::default(); ng],
            active: None,
            chosen: vec![0; ng],
            offsets: vec![Offset::default(); nr],
            switches: Vec::new(),
            last_record: vec![None; nr],
            last_kind: (HeadingKind::Hdt, Talker::HE),
            switches_seen: None,
            params: params.clone(),
        }
    }

    pub fn params(&self) -> &FleetParams {
        &self.params
    }

    pub fn gyros(&self) -> usize {
        self.engines.len()
    }

    pub fn receivers(&self) -> usize {
        self.engines[0].len()
    }

    /// The engine pairing gyro `g` with receiver `r`.
    pub fn engine(&self, g: usize, r: usize) -> &Engine {
        &self.engines[g][r]
    }

    pub fn engine_mut(&mut self, g: usize, r: usize) -> &mut Engine {
        &mut self.engines[g][r]
    }

    /// Every engine, with its gyro and receiver.
    pub fn engines_mut(&mut self) -> impl Iterator<Item = (usize, usize, &mut Engine)> {
        self.engines
            .iter_mut()
            .enumerate()
            .flat_map(|(g, row)| row.iter_mut().enumerate().map(move |(r, e)| (g, r, e)))
    }

    /// The gyro the output follows (none before the first accepted sentence).
    pub fn active(&self) -> Option<usize> {
        self.active
    }

    /// The receiver gyro `g`'s correction comes from.
    pub fn chosen(&self, g: usize) -> usize {
        self.chosen[g]
    }

    /// Receiver `r`'s offset from the primary (the primary's is 0).
    pub fn offset(&self, r: usize) -> Offset {
        self.offsets[r]
    }

    /// Whether gyro `g` is healthy at `t`.
    pub fn healthy(&self, g: usize, t: Micros) -> bool {
        self.health[g].healthy(t, self.params.stale_after)
    }

    /// The switches since the last call.
    pub fn take_switches(&mut self) -> Vec<Switch> {
        std::mem::take(&mut self.switches)
    }

    /// How lines of `input`'s unit `i` are parsed.
    pub fn parse_options(&self, input: Input, i: usize) -> ParseOptions {
        match input {
            Input::Gyro => self.engines[i][0].parse_options(input),
            Input::Attitude => self.engines[0][i].parse_options(input),
        }
    }

    /// Feeds one line of unit `i` of `input`. Returns the heading the output carries: a
    /// sentence of the gyro followed, corrected.
    pub fn handle(&mut self, t: Micros, input: Input, i: usize, line: &[u8]) -> Option<FleetOut> {
        let parsed = sentence::parse(line, self.parse_options(input, i));
        self.handle_parsed(t, input, i, parsed)
    }

    /// As [`Fleet::handle`], the line parsed with [`Fleet::parse_options`].
    pub fn handle_parsed(
        &mut self,
        t: Micros,
        input: Input,
        i: usize,
        parsed: Result<Sentence, Reject>,
    ) -> Option<FleetOut> {
        if let Ok(Sentence::ClockStep { .. }) = parsed {
            // The daemon's marker of a step of its clock, on the primary gyro's line: every
            // engine must know the gap in the stamps is no silence.
            for (_, _, e) in self.engines_mut() {
                e.handle_parsed(t, Input::Gyro, parsed);
            }
            return None;
        }
        match input {
            Input::Attitude => {
                let before = self.engines[0][i].attitude_records();
                for row in &mut self.engines {
                    row[i].handle_parsed(t, input, parsed);
                }
                if self.engines[0][i].attitude_records() == before {
                    return None;
                }
                self.last_record[i] = Some(t);
                self.backup(t, i, parsed.ok()?)
            }
            Input::Gyro => {
                let row = &mut self.engines[i];
                if let [e] = &mut row[..] {
                    let out = e.handle_parsed(t, input, parsed);
                    return self.after_gyro(t, i, std::slice::from_ref(&out));
                }
                let mut outs = [None; MAX_UNITS];
                for (o, e) in outs.iter_mut().zip(row.iter_mut()) {
                    *o = e.handle_parsed(t, input, parsed);
                }
                let n = row.len();
                self.after_gyro(t, i, &outs[..n])
            }
        }
    }

    /// A heading of gyro `g` already taken apart, as [`Engine::handle_gyro_heading`]: what
    /// [`Fleet::handle_parsed`] does with an HDT or THS of the gyro, without a [`Sentence`]
    /// (the replay's fast path).
    #[inline]
    pub fn handle_gyro_heading(
        &mut self,
        t: Micros,
        g: usize,
        heading: f64,
        kind: sentence::HeadingKind,
        talker: sentence::Talker,
    ) -> Option<FleetOut> {
        let row = &mut self.engines[g];
        if let [e] = &mut row[..] {
            let out = e.handle_gyro_heading(t, heading, kind, talker);
            return self.after_gyro(t, g, std::slice::from_ref(&out));
        }
        let mut outs = [None; MAX_UNITS];
        for (o, e) in outs.iter_mut().zip(row.iter_mut()) {
            *o = e.handle_gyro_heading(t, heading, kind, talker);
        }
        let n = row.len();
        self.after_gyro(t, g, &outs[..n])
    }

    /// Gyro `g`'s sentence at `t` made `outs` (one per receiver's engine): learns the offsets,
    /// picks the receiver and the gyro, and returns the heading if `g` is the one followed.
    fn after_gyro(&mut self, t: Micros, g: usize, outs: &[Option<Corrected>]) -> Option<FleetOut> {
        if outs.iter().all(Option::is_none) {
            return None;
        }
        // Offsets: while the primary's and receiver r's corrections both come from the GPS.
        if let Some(Some(p)) = outs.first() {
            if p.source == Source::Gps {
                for (r, o) in outs.iter().enumerate().skip(1) {
                    if let Some(o) = o.filter(|o| o.source == Source::Gps) {
                        self.offsets[r].add(wrap180(p.correction - o.correction));
                    }
                }
            }
        }
        let r = (0..outs.len())
            .find(|&r| outs[r].is_some_and(|o| o.source == Source::Gps))
            .unwrap_or(self.chosen[g]);
        let r = if outs[r].is_some() {
            r
        } else {
            (0..outs.len()).find(|&r| outs[r].is_some())?
        };
        self.chosen[g] = r;
        let mut c = outs[r]?;
        self.last_kind = (c.gyro_kind, c.gyro_talker);
        let off = self.aligned(r);
        if off != 0.0 {
            c.correction += off;
            c.corrected_heading = (c.gyro_heading + c.correction).rem_euclid(360.0);
        }
        self.gyro_ok(t, g);
        self.pick(t, g);
        (self.active == Some(g)).then_some(FleetOut {
            gyro: g,
            receiver: r,
            corrected: c,
        })
    }

    /// Receiver `i`'s record at `t` passed screening: with `backup` on and no gyro healthy, it
    /// goes out if `i` is the first receiver with a fresh record, aligned to the primary.
    fn backup(&mut self, t: Micros, i: usize, s: Sentence) -> Option<FleetOut> {
        if !self.params.backup {
            return None;
        }
        let stale = self.params.stale_after;
        if self.health.iter().any(|h| h.healthy(t, stale)) {
            return None;
        }
        let best = self
            .last_record
            .iter()
            .position(|l| l.is_some_and(|l| t - l <= RECORD_FRESH && l <= t))?;
        if best != i {
            return None;
        }
        let (heading, _) = attitude_heading(&s)?;
        let offset = if i == 0 {
            0.0
        } else {
            self.offsets[i].known()?
        };
        let (kind, talker) = self.last_kind;
        let g = self.active.unwrap_or(0);
        Some(FleetOut {
            gyro: g,
            receiver: i,
            corrected: Corrected {
                t,
                gyro_heading: f64::NAN,
                correction: 0.0,
                corrected_heading: (heading + offset).rem_euclid(360.0),
                source: Source::Backup,
                uncertainty: self.params.engine.uncertainty.gps_sd,
                speed_error: None,
                lead: 0.0,
                gyro_kind: kind,
                gyro_talker: talker,
            },
        })
    }

    fn gyro_ok(&mut self, t: Micros, g: usize) {
        let stale = self.params.stale_after;
        let h = &mut self.health[g];
        if !h.healthy(t, stale) {
            h.healthy_since = Some(t);
        }
        h.last_ok = Some(t);
    }

    /// Gyro `g` has just had an accepted sentence at `t`: does the output follow it now?
    fn pick(&mut self, t: Micros, g: usize) {
        let stale = self.params.stale_after;
        let why = match self.active {
            None => Some(SwitchWhy::Start),
            Some(a) if a == g => None,
            Some(a) => {
                let better_healthy = (0..g).any(|k| self.health[k].healthy(t, stale));
                // At the start every line opens within moments: a preferred gyro heard within
                // `stale_after` of the first takes over at once, without waiting for the hold.
                let starting = self
                    .switches_seen
                    .is_some_and(|(n, at)| n == 1 && t - at <= stale);
                if g < a && starting {
                    Some(SwitchWhy::Start)
                } else if !self.health[a].healthy(t, stale) && !better_healthy {
                    Some(SwitchWhy::Failed)
                } else if g < a
                    && self.health[g]
                        .healthy_since
                        .is_some_and(|s| t - s >= self.params.hold)
                {
                    Some(SwitchWhy::Returned)
                } else {
                    None
                }
            }
        };
        if let Some(why) = why {
            self.switches_seen = Some(match self.switches_seen {
                None => (1, t),
                Some((n, at)) if why == SwitchWhy::Start => (n, at),
                Some((n, _)) => (n + 1, t),
            });
            self.switches.push(Switch {
                t,
                from: self.active,
                to: g,
                why,
            });
            self.active = Some(g);
        }
    }

    /// The source a sentence of the gyro followed would have at `t` (`backup` while the
    /// backup heading goes out).
    pub fn source_at(&self, t: Micros) -> Source {
        if self.backup_now(t) {
            return Source::Backup;
        }
        let g = self.active.unwrap_or(0);
        let row = &self.engines[g];
        if row.iter().any(|e| e.source_at(t) == Source::Gps) {
            return Source::Gps;
        }
        row[self.chosen[g]].source_at(t)
    }

    /// Whether a backup heading goes out at `t`: it is on, no gyro is healthy, and a receiver
    /// has a fresh record.
    fn backup_now(&self, t: Micros) -> bool {
        let stale = self.params.stale_after;
        self.params.backup
            && !self.health.iter().any(|h| h.healthy(t, stale))
            && self
                .last_record
                .iter()
                .any(|l| l.is_some_and(|l| t - l <= RECORD_FRESH && l <= t))
    }

    /// How much gyro `g`'s correction from receiver `r` is moved to be the primary's.
    fn aligned(&self, r: usize) -> f64 {
        if r == 0 {
            0.0
        } else {
            self.offsets[r].known().unwrap_or(0.0)
        }
    }

    /// Gyro `g`'s status as its output has it: its chosen receiver's engine, with the
    /// correction and the model moved onto the primary receiver's reference.
    pub fn status(&self, g: usize) -> Status {
        let r = self.chosen[g];
        let mut st = self.engines[g][r].status();
        let off = self.aligned(r);
        st.correction = st.correction.map(|c| c + off);
        st.theta_m = st.theta_m.map(|c| c + off);
        st.theta_i = st.theta_i.map(|c| c + off);
        st
    }

    /// Turns step recording on in every engine.
    pub fn record_steps(&mut self, on: bool) {
        for (_, _, e) in self.engines_mut() {
            e.record_steps(on);
        }
    }

    /// The steps the engines of the gyro followed closed since the last call, from the
    /// receiver its correction came from (the others' are dropped).
    pub fn take_steps(&mut self) -> Vec<StepRecord> {
        let g = self.active.unwrap_or(0);
        let chosen = self.chosen[g];
        let mut out = Vec::new();
        for (gg, r, e) in self.engines_mut() {
            let s = e.take_steps();
            if gg == g && r == chosen {
                out = s;
            }
        }
        out
    }

    /// Closes what is open in every engine (the end of a replay).
    pub fn finish(&mut self) {
        for (_, _, e) in self.engines_mut() {
            e.finish();
        }
    }
}
