//! The tallies: lines and records dropped, counted by reason and by the input they came on.
//! [`Engine::stats`](super::Engine::stats) turns them into the maps of [`Stats`].

use super::{Input, Stats};

/// Rejections by reason. The reasons are `&'static str` names from a small fixed set, found by
/// address before by text, because a receiver that is off is rejected record after record and
/// a map lookup by text each time would cost more than the rest of the screening.
#[derive(Clone, Default)]
pub(super) struct Tally {
    slots: Vec<TallySlot>,
    /// The slot found last: a receiver that is off says so record after record, with the same
    /// reasons, so this is the usual answer.
    last: usize,
}

#[derive(Clone, Copy)]
struct TallySlot {
    why: &'static str,
    total: u64,
    gyro: u64,
    attitude: u64,
}

impl Tally {
    fn slot(&mut self, why: &'static str) -> &mut TallySlot {
        if self
            .slots
            .get(self.last)
            .is_some_and(|s| std::ptr::eq(s.why, why))
        {
            return &mut self.slots[self.last];
        }
        let i = match self.slots.iter().position(|s| std::ptr::eq(s.why, why)) {
            Some(i) => i,
            None => match self.slots.iter().position(|s| s.why == why) {
                Some(i) => i,
                None => {
                    self.slots.push(TallySlot {
                        why,
                        total: 0,
                        gyro: 0,
                        attitude: 0,
                    });
                    self.slots.len() - 1
                }
            },
        };
        self.last = i;
        &mut self.slots[i]
    }

    /// A rejection of a pair or of the engine's own making (a clock step, a restart).
    pub(super) fn reject(&mut self, why: &'static str) {
        self.slot(why).total += 1;
    }

    /// A rejection about the line itself, also counted for its input.
    pub(super) fn reject_line(&mut self, input: Input, why: &'static str) {
        let slot = self.slot(why);
        slot.total += 1;
        match input {
            Input::Gyro => slot.gyro += 1,
            Input::Attitude => slot.attitude += 1,
        }
    }

    /// Writes the counts into the maps of `s`.
    pub(super) fn fill(&self, s: &mut Stats) {
        for t in &self.slots {
            s.rejected.insert(t.why, t.total);
            if t.gyro > 0 {
                s.gyro_rejected.insert(t.why, t.gyro);
            }
            if t.attitude > 0 {
                s.attitude_rejected.insert(t.why, t.attitude);
            }
        }
    }
}
