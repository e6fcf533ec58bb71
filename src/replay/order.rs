//! The order in which a replay takes the lines of several raw logs: the order the daemon saw
//! them in, as far as their timestamps tell it.
//!
//! Each file is in the order its lines arrived, and its stamps are the logging PC's clock at
//! arrival. While that clock runs on, the earliest stamp among the files' next lines is the
//! line that came first. When the clock steps back (NTP or an operator setting it), the lines
//! after the step carry stamps that sort before the ones just logged: merged by stamp alone, an
//! hour's step back would feed an hour of gyro lines before the GPS line logged just before the
//! step, and the replay would no longer reproduce what went out live.
//!
//! So the stamps are read in *epochs*: a file whose next stamp is more than [`CLOCK_BACK`]
//! behind its previous one has crossed a step, and its lines from there on belong to the next
//! epoch. Every line of an epoch comes before every line of a later one; within an epoch, the
//! earliest stamp goes first, ties to the file given first.
//!
//! When a step is first seen, at the stamp `p` of the last line taken, every other file's next
//! line is placed once, by its stamp: one more than [`CLOCK_BACK`] before `p` is after the step
//! (a line from before it would already have been taken); one within [`CLOCK_BACK`] of `p` is
//! before it (that file will show the step itself, when it crosses); one more than
//! [`CLOCK_BACK`] after `p` is after it — a file silent across the step for longer than the
//! clock went back, whose stamps do not go back — provided the lines run at a second or faster
//! up to the step (a gyro does). That rule is applied only to the line waiting at the moment:
//! the lines that follow keep their file's epoch, so a file that went quiet before the step
//! (a GPS dropout) and is the first to show it does not push the other file's remaining lines
//! from before the step after it.
//!
//! What stamps cannot tell: a file whose *first* line comes after a step, stamped inside the
//! span the clock went back over, reads as a line from before it; and a file that logs a line
//! within a second of the step, then stays silent for longer than the step, stays in the epoch
//! before it.

use crate::time::{Micros, MICROS_PER_SEC};

/// A stamp this far behind its file's previous one is a step of the clock, not jitter: the
/// engine's own threshold for a clock step back.
pub const CLOCK_BACK: Micros = MICROS_PER_SEC;

#[derive(Clone, Copy, Default)]
struct File {
    /// The next line's epoch and stamp; `None` at the end of the file.
    head: Option<(u32, Micros)>,
    /// The epoch and stamp of the line taken before it.
    prev: Option<(u32, Micros)>,
}

/// The merge order over files identified by index (the order they were given in).
pub struct StepOrder {
    files: Vec<File>,
    /// The latest epoch any file has reached: how many steps back have been seen.
    epoch: u32,
    /// The stamp of the last line taken.
    last: Option<Micros>,
}

impl StepOrder {
    pub fn new(files: usize) -> StepOrder {
        StepOrder {
            files: vec![File::default(); files],
            epoch: 0,
            last: None,
        }
    }

    /// Sets file `f`'s next line: its stamp, or `None` when the file has ended. Call it for
    /// every file at the start and again each time one of its lines has been taken.
    #[inline]
    pub fn set_head(&mut self, f: usize, t: Option<Micros>) {
        let file = &mut self.files[f];
        file.head = t.map(|t| match file.prev {
            Some((e, p)) if t < p - CLOCK_BACK => (e + 1, t),
            Some((e, _)) => (e, t),
            None => (0, t),
        });
        if let Some((e, _)) = file.head {
            if e > self.epoch {
                self.stepped(f, e);
            }
        }
    }

    /// File `f` is the first to show the step into epoch `e`: places the other files' next
    /// lines against it (see the module's documentation).
    #[cold]
    fn stepped(&mut self, f: usize, e: u32) {
        self.epoch = e;
        let Some(p) = self.last else { return };
        for (g, file) in self.files.iter_mut().enumerate() {
            if let Some((ge, gt)) = file.head.as_mut() {
                if g != f && *ge < e && !(p - CLOCK_BACK..=p + CLOCK_BACK).contains(gt) {
                    *ge = e;
                }
            }
        }
    }

    /// The file whose next line goes first; `None` when every file has ended.
    #[inline]
    pub fn first(&self) -> Option<usize> {
        let mut best: Option<(usize, (u32, Micros))> = None;
        for (i, f) in self.files.iter().enumerate() {
            if let Some(h) = f.head {
                if best.is_none_or(|(_, b)| h < b) {
                    best = Some((i, h));
                }
            }
        }
        best.map(|b| b.0)
    }

    /// Records that file `f`'s next line was taken; then give it its new head.
    #[inline]
    pub fn take(&mut self, f: usize) {
        let h = self.files[f].head.take();
        if let Some((_, t)) = h {
            self.last = Some(t);
        }
        self.files[f].prev = h;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: Micros = MICROS_PER_SEC;

    /// The files' lines (stamps) in the order `StepOrder` takes them: (file, stamp).
    fn merged(files: &[Vec<Micros>]) -> Vec<(usize, Micros)> {
        let mut o = StepOrder::new(files.len());
        let mut at = vec![0; files.len()];
        for (f, lines) in files.iter().enumerate() {
            o.set_head(f, lines.first().copied());
        }
        let mut out = Vec::new();
        while let Some(f) = o.first() {
            out.push((f, files[f][at[f]]));
            o.take(f);
            at[f] += 1;
            o.set_head(f, files[f].get(at[f]).copied());
        }
        out
    }

    /// A run as the daemon saw it: a 10 Hz gyro (file 0) and a 2 Hz GPS (file 1) from real time
    /// 0 to `secs`, the GPS silent over `quiet` (real seconds), the clock stepped by
    /// `steps[k].1` at real time `steps[k].0`. Returns the live order, (file, stamp), and the
    /// two files.
    fn run(
        secs: i64,
        quiet: (i64, i64),
        steps: &[(i64, Micros)],
    ) -> (Vec<(usize, Micros)>, [Vec<Micros>; 2]) {
        let clock = |real: Micros| {
            real + steps
                .iter()
                .filter(|(at, _)| real >= at * S)
                .map(|s| s.1)
                .sum::<Micros>()
        };
        let mut live = Vec::new();
        let mut files = [Vec::new(), Vec::new()];
        for k in 0..secs * 10 {
            let real = k * S / 10;
            live.push((0, clock(real)));
            let g = real + 30_000;
            if k % 5 == 0 && !(quiet.0 * S..quiet.1 * S).contains(&g) {
                live.push((1, clock(g)));
            }
        }
        for &(f, t) in &live {
            files[f].push(t);
        }
        (live, files)
    }

    #[test]
    fn without_steps_it_is_the_merge_by_stamp_ties_to_the_first_file() {
        let got = merged(&[vec![1, 3, 3, 7], vec![2, 3, 6, 8]]);
        let want = vec![
            (0, 1),
            (1, 2),
            (0, 3),
            (0, 3),
            (1, 3),
            (1, 6),
            (0, 7),
            (1, 8),
        ];
        assert_eq!(got, want);
        let (live, files) = run(60, (20, 40), &[]);
        assert_eq!(merged(&files), live);
    }

    #[test]
    fn jitter_under_a_second_is_not_a_step() {
        // Stamps out of order by 0.4 s within a file: the merge by stamp, as before.
        let got = merged(&[
            vec![10 * S, 9 * S + 600_000, 11 * S],
            vec![10 * S + 500_000],
        ]);
        let want = [10 * S, 9 * S + 600_000, 10 * S + 500_000, 11 * S];
        assert_eq!(got.iter().map(|x| x.1).collect::<Vec<_>>(), want);
    }

    #[test]
    fn both_files_across_a_step_back_go_in_the_live_order() {
        for back in [2 * S, 600 * S, 3600 * S, 86_400 * S] {
            let (live, files) = run(120, (0, 0), &[(60, -back)]);
            assert_eq!(merged(&files), live, "step back {back} us");
        }
    }

    #[test]
    fn a_gps_dropout_across_a_step_back_goes_in_the_live_order() {
        // Silent from 50 s to 70 s, the clock back 600 s at 60 s: the GPS is the first file to
        // show the step (its next stamp is behind its last), while the gyro still has ten
        // seconds of lines from before it.
        let (live, files) = run(120, (50, 70), &[(60, -600 * S)]);
        assert_eq!(merged(&files), live);
        // Silent for longer than the step (5 s back, silent 50-80 s): its stamps never go
        // back, and the gyro is the one to show the step.
        let (live, files) = run(120, (50, 80), &[(60, -5 * S)]);
        assert_eq!(merged(&files), live);
    }

    #[test]
    fn two_steps_back_and_one_forward() {
        let steps = [(40, -300 * S), (70, 3600 * S), (100, -30 * S)];
        let (live, files) = run(150, (0, 0), &steps);
        assert_eq!(merged(&files), live);
        let (live, files) = run(150, (65, 90), &steps);
        assert_eq!(merged(&files), live);
    }

    #[test]
    fn the_merge_by_stamp_alone_gets_a_step_back_wrong() {
        // What the epochs are for: by stamp alone an hour's step back puts an hour's gyro lines
        // before the GPS lines logged just before it.
        let (live, files) = run(120, (0, 0), &[(60, -3600 * S)]);
        let mut by_stamp: Vec<(usize, Micros)> = files
            .iter()
            .enumerate()
            .flat_map(|(f, v)| v.iter().map(move |&t| (f, t)))
            .collect();
        by_stamp.sort_by_key(|&(f, t)| (t, f));
        assert_ne!(by_stamp, live);
    }
}
