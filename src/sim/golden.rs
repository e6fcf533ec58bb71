//! Pins the simulator's output: hashes of every event (time, input, line, truth) of short runs
//! over the scenarios, formats, rates and fault settings, taken before a change that must not
//! alter them (the second gyro and receiver of issue 27 leave the default run byte for byte as
//! it was).

use super::*;

/// FNV-1a over everything an event carries.
fn hash_run(cfg: SimConfig) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for ev in Simulator::new(cfg).unwrap() {
        eat(&ev.t.to_le_bytes());
        eat(&[matches!(ev.input, Input::Gyro) as u8]);
        eat(ev.line.as_bytes());
        if let Some(t) = ev.truth {
            for v in [
                t.true_heading,
                t.gyro_heading,
                t.true_correction,
                t.speed_kn,
                t.latitude,
            ] {
                eat(&v.to_bits().to_le_bytes());
            }
            eat(&t.t.to_le_bytes());
            eat(&[t.gps_available as u8]);
        }
    }
    h
}

/// The pinned runs: (what, configuration).
fn runs() -> Vec<(String, SimConfig)> {
    let mut out = vec![];
    for scenario in Scenario::ALL {
        for format in AttitudeKind::ALL {
            for faults in [true, false] {
                for seed in [1, 2] {
                    let mut c = SimConfig {
                        scenario,
                        attitude_format: format,
                        faults,
                        seed,
                        hours: 0.4,
                        ..SimConfig::default()
                    };
                    if scenario == Scenario::Powerfail {
                        // Across the power cut and the reacquisition after it.
                        c.start += (15 * 3600 + 50 * 60) * MICROS_PER_SEC;
                    }
                    out.push((
                        format!("{scenario} {format} faults {faults} seed {seed}"),
                        c,
                    ));
                }
            }
        }
    }
    // Fast lines, whose bursts overlap the next epoch's.
    out.push((
        "box ashtech 20 Hz gyro 50 Hz".into(),
        SimConfig {
            hours: 0.1,
            gyro_hz: 50.0,
            attitude_hz: 20.0,
            ..SimConfig::default()
        },
    ));
    out
}

#[test]
fn default_runs_are_unchanged() {
    let got: Vec<(String, u64)> = runs()
        .into_iter()
        .map(|(name, c)| (name, hash_run(c)))
        .collect();
    for ((name, h), (pname, ph)) in got.iter().zip(PINNED) {
        assert_eq!(name, pname);
        assert_eq!(*h, *ph, "{name}: the run changed");
    }
    assert_eq!(got.len(), PINNED.len());
}

/// Taken at d12aa12, before the second units.
const PINNED: &[(&str, u64)] = &[
    ("box ashtech faults true seed 1", 0xc4ff4765ca26ddcd),
    ("box ashtech faults true seed 2", 0x53c5f33cdf20b1d7),
    ("box ashtech faults false seed 1", 0x5caf40dcd964e8e9),
    ("box ashtech faults false seed 2", 0xd9f6cf77b3d2ae3c),
    ("box posmv faults true seed 1", 0x091a6e5083d89fb9),
    ("box posmv faults true seed 2", 0x3e79f24d0fccd701),
    ("box posmv faults false seed 1", 0xd12a106ca3660205),
    ("box posmv faults false seed 2", 0xbc48d6174c886fca),
    ("box seapath faults true seed 1", 0x1fe554ef7267f5aa),
    ("box seapath faults true seed 2", 0x18d3b0fb253c4e07),
    ("box seapath faults false seed 1", 0x76a2a9a1b1d89eb4),
    ("box seapath faults false seed 2", 0x8966f327ee72f129),
    ("drake ashtech faults true seed 1", 0xf06d16f124717130),
    ("drake ashtech faults true seed 2", 0x43a2f717608644e1),
    ("drake ashtech faults false seed 1", 0xb93c8275b1bd85e4),
    ("drake ashtech faults false seed 2", 0x6f30d2587885ea33),
    ("drake posmv faults true seed 1", 0xcb9813c1a947e814),
    ("drake posmv faults true seed 2", 0xb689548cc251264c),
    ("drake posmv faults false seed 1", 0x9b54a8620ea1887e),
    ("drake posmv faults false seed 2", 0x9c73d9133b3bfab1),
    ("drake seapath faults true seed 1", 0xd728a11b57b77f8b),
    ("drake seapath faults true seed 2", 0x27e4c9a0f2f828be),
    ("drake seapath faults false seed 1", 0x7a3c6476fda196d0),
    ("drake seapath faults false seed 2", 0xd9da0bd65c070f83),
    ("powerfail ashtech faults true seed 1", 0xb42e13cd806f1461),
    ("powerfail ashtech faults true seed 2", 0x2bda759d5352449a),
    ("powerfail ashtech faults false seed 1", 0x75e9ece4548ebfa2),
    ("powerfail ashtech faults false seed 2", 0x195b5b7a39ac2154),
    ("powerfail posmv faults true seed 1", 0xa67a793dbd363fd3),
    ("powerfail posmv faults true seed 2", 0x567c99247f8c2df6),
    ("powerfail posmv faults false seed 1", 0x28693c2dacb0158f),
    ("powerfail posmv faults false seed 2", 0xf65b0d76313e9f39),
    ("powerfail seapath faults true seed 1", 0x5c20fe1d10c8c323),
    ("powerfail seapath faults true seed 2", 0x35ee0ba30c993c4b),
    ("powerfail seapath faults false seed 1", 0x3fc3cfe268e9e0cd),
    ("powerfail seapath faults false seed 2", 0x4563e1e136d63a51),
    ("stationary ashtech faults true seed 1", 0x329605a5edbce131),
    ("stationary ashtech faults true seed 2", 0x4d6eb59136967e18),
    ("stationary ashtech faults false seed 1", 0xcd6fd34326026420),
    ("stationary ashtech faults false seed 2", 0x5465989d876bee91),
    ("stationary posmv faults true seed 1", 0xbf76251332a7155a),
    ("stationary posmv faults true seed 2", 0x169feb4e0f3f1f74),
    ("stationary posmv faults false seed 1", 0xbcc871f36d7dc57f),
    ("stationary posmv faults false seed 2", 0x7919effc72c0a6fd),
    ("stationary seapath faults true seed 1", 0x4ecd7337ad60c8b7),
    ("stationary seapath faults true seed 2", 0x5ec65bbf9070113a),
    ("stationary seapath faults false seed 1", 0x0254f5980010f29f),
    ("stationary seapath faults false seed 2", 0x8bf8b5ab587e03be),
    ("box ashtech 20 Hz gyro 50 Hz", 0xc90daf90c9955277),
];
