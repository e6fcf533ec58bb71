//! What recent attitude lines look like, by sentence type: how the unused-attitude warning
//! names the format the lines are in when it is not `attitude.format`.

use super::*;

/// What an attitude line looks like, by its sentence type: how the unused-attitude warning
/// names lines that do not match `attitude.format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum LineKind {
    Ashtech,
    PosMv,
    Seapath,
    Hdt,
    Navigation,
}

impl LineKind {
    const ALL: [LineKind; 5] = [
        LineKind::Ashtech,
        LineKind::PosMv,
        LineKind::Seapath,
        LineKind::Hdt,
        LineKind::Navigation,
    ];

    /// The kind of `line` by its address (and, for `$PASHR`, its first field); `None` for a type
    /// no attitude format reads.
    pub(super) fn of(line: &[u8]) -> Option<LineKind> {
        let rest = line.strip_prefix(b"$")?;
        let comma = rest.iter().position(|&b| b == b',')?;
        let (address, fields) = (&rest[..comma], &rest[comma + 1..]);
        if address == b"PASHR" {
            let first = fields.split(|&b| b == b',' || b == b'*').next()?;
            return Some(if crate::sentence::posmv::is_time(first) {
                LineKind::PosMv
            } else {
                LineKind::Ashtech
            });
        }
        if address == b"PSXN" {
            return Some(LineKind::Seapath);
        }
        if address.len() != 5 {
            return None;
        }
        match &address[2..] {
            b"PAT" => Some(LineKind::Ashtech),
            b"HDT" | b"THS" => Some(LineKind::Hdt),
            b"GGA" | b"RMC" | b"VTG" => Some(LineKind::Navigation),
            _ => None,
        }
    }

    pub(super) fn words(self) -> &'static str {
        match self {
            LineKind::Ashtech => "Ashtech $PASHR,ATT / $GPPAT",
            LineKind::PosMv => "POS MV $PASHR (a time in field 1)",
            LineKind::Seapath => "Seapath $PSXN",
            LineKind::Hdt => "plain $--HDT / $--THS headings",
            LineKind::Navigation => "navigation only ($--GGA, $--RMC, $--VTG: no heading)",
        }
    }

    /// Whether `attitude.format = f` reads lines of this kind.
    pub(super) fn fits(self, f: AttitudeFormat) -> bool {
        match (self, f) {
            (LineKind::Navigation, _) => false,
            (_, AttitudeFormat::Auto) => true,
            (LineKind::Ashtech, AttitudeFormat::Ashtech)
            | (LineKind::PosMv, AttitudeFormat::Posmv)
            | (LineKind::Seapath, AttitudeFormat::Seapath)
            | (LineKind::Hdt, AttitudeFormat::Hdt) => true,
            _ => false,
        }
    }
}

/// Attitude lines counted by [`LineKind`] since the engine last accepted a pair.
#[derive(Debug, Default)]
pub(super) struct Looks {
    pub(super) counts: [u64; 5],
    /// The engine's accepted pairs when the count began.
    pub(super) pairs_accepted: u64,
}

impl Looks {
    pub(super) fn count(&mut self, line: &[u8]) {
        if let Some(k) = LineKind::of(line) {
            self.counts[k as usize] += 1;
        }
    }

    /// The commonest kind of line carrying a heading; navigation only when there is none.
    pub(super) fn most(&self) -> Option<LineKind> {
        let best = |kinds: &mut dyn Iterator<Item = LineKind>| {
            kinds
                .filter(|&k| self.counts[k as usize] > 0)
                .max_by_key(|&k| self.counts[k as usize])
        };
        best(
            &mut LineKind::ALL
                .into_iter()
                .filter(|&k| k != LineKind::Navigation),
        )
        .or_else(|| best(&mut std::iter::once(LineKind::Navigation)))
    }
}
