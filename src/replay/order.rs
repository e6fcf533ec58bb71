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
//! A file need not show a step itself: a 2 Hz GPS does not see a step back of 1.3 s (its stamps
//! still go forward), and one silent across a step for longer than the clock went back never
//! goes back at all. So when a step is first seen, at the stamp `p` of the last line taken,
//! every line of a file still in an earlier epoch is placed by its stamp, whenever it comes
//! up: within [`CLOCK_BACK`] of `p` it can be from before the step (that file, if it was, will
//! show the step itself when it crosses); further from `p` on either side it is after it (a
//! line from before the step stamped earlier would already have been taken; one stamped later
//! would need a clock that ran past `p`, and `p` is where it stepped).
//!
//! What stamps cannot tell, and where the order is then about as far from the live one as by
//! stamp alone, and no further: a file that is the first to show a step after a dropout that
//! began before it (its `p` is from before the dropout, so the other file's last seconds before
//! the step read as after it); a step smaller than a second plus a slow file's interval, for
//! that second or two; and a file whose *first* line comes after a step back, stamped inside
//! the span the clock went back over.

pub use crate::engine::CLOCK_BACK;
use crate::time::Micros;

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
    /// `steps[k]`: the stamp of the last line taken when the step into epoch `k + 1` was first
    /// seen. The latest epoch is `steps.len()`.
    steps: Vec<Micros>,
    /// The stamp of the last line taken.
    last: Option<Micros>,
}

impl StepOrder {
    pub fn new(files: usize) -> StepOrder {
        StepOrder {
            files: vec![File::default(); files],
            steps: Vec::new(),
            last: None,
        }
    }

    /// Sets file `f`'s next line: its stamp, or `None` when the file has ended. Call it for
    /// every file at the start and again each time one of its lines has been taken.
    #[inline(always)]
    pub fn set_head(&mut self, f: usize, t: Option<Micros>) {
        // Every line of a replay comes through here: the usual case, no step seen anywhere and
        // none in this file's next line, is the one `settle_head` would reach with no steps to
        // walk, without the call.
        let file = &mut self.files[f];
        match (t, file.prev) {
            (Some(t), Some((e, p))) if self.steps.is_empty() && t >= p - CLOCK_BACK => {
                file.head = Some((e, t));
            }
            _ => self.settle_head(f, t),
        }
    }

    #[inline(never)]
    fn settle_head(&mut self, f: usize, t: Option<Micros>) {
        let Some(t) = t else {
            self.files[f].head = None;
            return;
        };
        let file = &mut self.files[f];
        let e = match file.prev {
            Some((e, p)) if t < p - CLOCK_BACK => e + 1,
            Some((e, _)) => e,
            None => 0,
        };
        if e as usize > self.steps.len() {
            self.stepped(f);
        }
        self.place(f, e, t);
    }

    /// File `f` is the first to show the step into the next epoch (a file's epoch is at most
    /// the latest, so a step back takes it one past): places the other files' next lines against
    /// it (see the module's documentation).
    #[cold]
    fn stepped(&mut self, f: usize) {
        // `f` stepped back from a line it had taken, so one has been.
        self.steps
            .push(self.last.expect("a step is seen after a line was taken"));
        for g in 0..self.files.len() {
            if let (true, Some((ge, gt))) = (g != f, self.files[g].head) {
                self.place(g, ge, gt);
            }
        }
    }

    /// Sets `f`'s head to the line stamped `t`, in epoch `e` or a later one: a line stays in an
    /// epoch that has ended only while it is within [`CLOCK_BACK`] of the stamp where it ended.
    #[inline]
    fn place(&mut self, f: usize, mut e: u32, t: Micros) {
        while let Some(&p) = self.steps.get(e as usize) {
            if (p - CLOCK_BACK..=p + CLOCK_BACK).contains(&t) {
                break;
            }
            e += 1;
        }
        self.files[f].head = Some((e, t));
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
    use crate::time::MICROS_PER_SEC;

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

    /// How far, in lines, the line furthest from its live place is in `got`.
    fn displacement(got: &[(usize, Micros)], live: &[(usize, Micros)]) -> usize {
        let mut at = std::collections::HashMap::new();
        for (i, x) in live.iter().enumerate() {
            at.entry(*x).or_insert(i);
        }
        got.iter()
            .enumerate()
            .map(|(i, x)| i.abs_diff(at[x]))
            .max()
            .unwrap_or(0)
    }

    /// How far from the live order `StepOrder` and the merge by stamp alone each put a line.
    fn displacements(live: &[(usize, Micros)], files: &[Vec<Micros>]) -> (usize, usize) {
        (
            displacement(&merged(files), live),
            displacement(&by_stamp(files), live),
        )
    }

    fn by_stamp(files: &[Vec<Micros>]) -> Vec<(usize, Micros)> {
        let mut v: Vec<(usize, Micros)> = files
            .iter()
            .enumerate()
            .flat_map(|(f, v)| v.iter().map(move |&t| (f, t)))
            .collect();
        v.sort_by_key(|&(f, t)| (t, f));
        v
    }

    #[test]
    fn a_gps_dropout_across_a_step_back_goes_in_the_live_order() {
        // Silent for longer than the step (5 s back, silent 50-80 s): its stamps never go
        // back, and the gyro is the one to show the step.
        let (live, files) = run(120, (50, 80), &[(60, -5 * S)]);
        assert_eq!(merged(&files), live);
        // Silent from 50 s to 70 s, the clock back 600 s at 60 s: the GPS is the first file to
        // show the step (its next stamp is behind its last), while the gyro still has ten
        // seconds from before it, which its stamps place after the step. What stamps cannot
        // tell: about as far from the live order as the merge by stamp alone, and no further.
        let (live, files) = run(700, (50, 70), &[(60, -600 * S)]);
        let (new, old) = displacements(&live, &files);
        assert!(new <= old + old / 20, "{new} lines against {old}");
    }

    #[test]
    fn a_step_too_small_for_a_slow_file_to_show_does_no_lasting_harm() {
        // A step back of 1.2-1.9 s: the 10 Hz gyro's stamps go back by more than a second, the
        // 2 Hz GPS's do not. The GPS is placed by its stamps, so the order is off for a second
        // or two around the step, as by stamp alone, and never for the rest of the file.
        for back in [1_200_000, 1_300_000, 1_450_000, 1_900_000] {
            let (live, files) = run(600, (0, 0), &[(60, -back)]);
            let (new, old) = displacements(&live, &files);
            assert!(
                new <= old.max(30),
                "step {back} us: {new} lines against {old}"
            );
        }
        // The GPS back within a second of the step's stamp after a dropout across it.
        let (live, files) = run(600, (50, 66), &[(60, -5 * S)]);
        let (new, old) = displacements(&live, &files);
        assert!(new <= old.max(30), "{new} lines against {old}");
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
        assert_ne!(by_stamp(&files), live);
    }
}
