//! Where an input's bytes come from: exactly one of `port` (a serial line), `udp` (datagrams
//! received on an address, optionally a multicast `group` joined on an `interface`, from the
//! `allow`ed senders) or `tcp` (a connection to an NMEA server). Checked here, after the bounds,
//! so that two sources for one input, or one address for two inputs, are refused with the file,
//! line and key, before anything opens (docs/network-inputs.md).

use super::locate::find_key_line;
use super::{Config, ConfigError};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};

/// One input table's source keys, as written.
pub struct InputKeys<'a> {
    /// The table as the file writes it: `gyro`, `attitude`, or `gyro[1]` for the second of
    /// several `[[gyro]]`.
    pub table: String,
    pub port: &'a Option<PathBuf>,
    pub baud: u32,
    pub udp: &'a Option<String>,
    pub group: &'a Option<String>,
    pub interface: &'a Option<String>,
    pub allow: &'a [String],
    pub tcp: &'a Option<String>,
}

/// A udp input, checked.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UdpSource {
    /// Where the socket is bound.
    pub bind: SocketAddr,
    /// A multicast group joined, and the local interface address it is joined on
    /// (unspecified: the kernel picks by its routes).
    pub group: Option<(Ipv4Addr, Ipv4Addr)>,
    /// Senders accepted; empty: any.
    pub allow: Vec<IpAddr>,
}

/// An input's one source, checked.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    Serial {
        path: PathBuf,
        baud: u32,
    },
    Udp(UdpSource),
    /// `HOST:PORT`, resolved at each connect.
    Tcp(String),
}

impl Source {
    /// How `gyrofix status` and the log name it: the device path, `udp 0.0.0.0:10110`,
    /// `udp 239.192.0.1 on 0.0.0.0:10110`, `tcp host:4001`.
    pub fn describe(&self) -> String {
        match self {
            Source::Serial { path, .. } => path.display().to_string(),
            Source::Udp(u) => match u.group {
                Some((g, _)) => format!("udp {g} on {}", u.bind),
                None => format!("udp {}", u.bind),
            },
            Source::Tcp(a) => format!("tcp {a}"),
        }
    }
}

impl Config {
    /// Every input table's source keys: the gyros, then the attitude receivers, in the file's
    /// order.
    pub fn input_keys(&self) -> Vec<InputKeys<'_>> {
        let gyros = self
            .gyro
            .iter()
            .zip(self.gyro_tables())
            .map(|(g, table)| InputKeys {
                table,
                port: &g.port,
                baud: g.baud,
                udp: &g.udp,
                group: &g.group,
                interface: &g.interface,
                allow: &g.allow,
                tcp: &g.tcp,
            });
        let receivers =
            (self.attitude.iter().zip(self.attitude_tables())).map(|(a, table)| InputKeys {
                table,
                port: &a.port,
                baud: a.baud,
                udp: &a.udp,
                group: &a.group,
                interface: &a.interface,
                allow: &a.allow,
                tcp: &a.tcp,
            });
        gyros.chain(receivers).collect()
    }

    /// Each gyro's source (`None`: not set), as checked by [`Config::parse`].
    pub fn gyro_sources(&self) -> Vec<Option<Source>> {
        let mut all = self.checked_sources();
        all.truncate(self.gyro.len());
        all
    }

    /// Each attitude receiver's source (`None`: not set), as checked by [`Config::parse`].
    pub fn attitude_sources(&self) -> Vec<Option<Source>> {
        self.checked_sources().split_off(self.gyro.len())
    }

    /// Every input's source, in [`Config::input_keys`] order.
    fn checked_sources(&self) -> Vec<Option<Source>> {
        let keys = self.input_keys();
        keys.iter()
            .map(|k| {
                k.source()
                    .unwrap_or_else(|(_, m)| panic!("unchecked source: {m}"))
            })
            .collect()
    }

    pub(super) fn validate_sources(&self, text: &str, path: &Path) -> Result<(), ConfigError> {
        let err = |key: String, message: String| ConfigError {
            file: path.to_owned(),
            line: find_key_line(text, &key),
            key: Some(key),
            message,
        };
        let mut seen: Vec<(String, Source)> = Vec::new();
        for (i, keys) in self.input_keys().into_iter().enumerate() {
            let source = keys
                .source()
                .map_err(|(k, m)| err(format!("{}.{k}", keys.table), m))?;
            // The primary pair's missing sources are the preflight's: `run` refuses a missing
            // gyro, warns of a missing receiver, and replay needs neither. A later entry without
            // one has nothing to read and is a slip.
            let first = i == 0 || i == self.gyro.len();
            let Some(source) = source else {
                if first {
                    continue;
                }
                return Err(err(
                    format!("{}.port", keys.table),
                    format!(
                        "{} has no `port`, `udp` or `tcp`: every {} after the first reads a line \
                         of its own (or leave the table out)",
                        keys.header(),
                        if i < self.gyro.len() {
                            "gyro"
                        } else {
                            "attitude receiver"
                        }
                    ),
                ));
            };
            let key = format!("{}.{}", keys.table, keys.source_key());
            for (first, other) in &seen {
                if let Some(why) = same_source(other, &source) {
                    return Err(err(
                        key,
                        format!("{why} as {first}: one source per input, or two tasks split its sentences"),
                    ));
                }
            }
            seen.push((key, source));
        }
        Ok(())
    }
}

/// Whether two inputs' sources are one (serial paths are compared in the preflight, which
/// resolves links).
fn same_source(a: &Source, b: &Source) -> Option<String> {
    match (a, b) {
        (Source::Udp(a), Source::Udp(b)) if a.bind.port() == b.bind.port() => {
            let overlap = a.bind.ip() == b.bind.ip()
                || a.bind.ip().is_unspecified()
                || b.bind.ip().is_unspecified();
            overlap.then(|| format!("udp port {} is the same", b.bind.port()))
        }
        (Source::Tcp(a), Source::Tcp(b)) if a == b => Some(format!("tcp `{b}` is the same")),
        _ => None,
    }
}

impl InputKeys<'_> {
    /// The key that names the source, for messages: `port`, `udp` or `tcp`.
    fn source_key(&self) -> &'static str {
        if self.udp.is_some() {
            "udp"
        } else if self.tcp.is_some() {
            "tcp"
        } else {
            "port"
        }
    }

    /// The table as messages name it: `[gyro]`, or `gyro[1]` (the second `[[gyro]]`).
    fn header(&self) -> String {
        if self.table.contains('[') {
            self.table.clone()
        } else {
            format!("[{}]", self.table)
        }
    }

    /// The source these keys name, or the key that is wrong and why.
    pub fn source(&self) -> Result<Option<Source>, (&'static str, String)> {
        let set: Vec<&'static str> = [
            ("port", self.port.is_some()),
            ("udp", self.udp.is_some()),
            ("tcp", self.tcp.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, s)| s.then_some(k))
        .collect();
        if let [first, second, ..] = set[..] {
            return Err((
                second,
                format!(
                    "{} has both `{first}` and `{second}`: an input reads exactly one source \
                     (port, udp or tcp)",
                    self.header()
                ),
            ));
        }
        // The keys that only a udp input reads.
        if self.udp.is_none() {
            for (k, set) in [
                ("group", self.group.is_some()),
                ("interface", self.interface.is_some()),
                ("allow", !self.allow.is_empty()),
            ] {
                if set {
                    return Err((
                        k,
                        format!("`{k}` is for a udp input, and this one has no `udp`"),
                    ));
                }
            }
        }
        if let Some(p) = self.port {
            return Ok(Some(Source::Serial {
                path: p.clone(),
                baud: self.baud,
            }));
        }
        if let Some(t) = self.tcp {
            let ok = t
                .rsplit_once(':')
                .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok_and(|p| p != 0));
            if !ok {
                return Err((
                    "tcp",
                    format!("`{t}` is not HOST:PORT, like \"192.168.1.20:4001\""),
                ));
            }
            return Ok(Some(Source::Tcp(t.clone())));
        }
        let Some(u) = self.udp else { return Ok(None) };
        let bind: SocketAddr = u.parse().map_err(|_| {
            (
                "udp",
                format!("`{u}` is not ADDR:PORT, like \"0.0.0.0:10110\" (an address, not a name)"),
            )
        })?;
        if bind.port() == 0 {
            return Err((
                "udp",
                format!("`{u}`: port 0 is a port the kernel picks, no sender would know it"),
            ));
        }
        let group = match self.group {
            None => None,
            Some(g) => {
                let g: Ipv4Addr = g
                    .parse()
                    .ok()
                    .filter(Ipv4Addr::is_multicast)
                    .ok_or(("group", format!("`{g}` is not an IPv4 multicast address (224.0.0.0 to 239.255.255.255; 61162-450 uses 239.192.0.x)")))?;
                let iface = match self.interface {
                    None => Ipv4Addr::UNSPECIFIED,
                    Some(i) => i.parse().map_err(|_| {
                        (
                            "interface",
                            format!("`{i}` is not the IPv4 address of a local interface, like \"192.168.1.10\""),
                        )
                    })?,
                };
                Some((g, iface))
            }
        };
        if group.is_none() && self.interface.is_some() {
            return Err((
                "interface",
                "`interface` says where to join a multicast `group`, and there is none".into(),
            ));
        }
        let allow = self
            .allow
            .iter()
            .map(|a| {
                a.parse::<IpAddr>().map_err(|_| {
                    (
                        "allow",
                        format!("`{a}` is not an IP address, like \"10.1.2.3\""),
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(Some(Source::Udp(UdpSource { bind, group, allow })))
    }
}

#[cfg(test)]
mod tests {
    use super::super::Config;
    use std::path::Path;

    fn err(text: &str) -> String {
        Config::parse(text, Path::new("f.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn two_sources_are_refused_with_file_line_and_key() {
        let e = err("[gyro]\nport = \"/dev/ttyS0\"\nudp = \"0.0.0.0:10110\"\n");
        assert!(
            e.starts_with("f.toml:3: key `gyro.udp`: [gyro] has both `port` and `udp`"),
            "{e}"
        );
        let e = err("[attitude]\nudp = \"0.0.0.0:10110\"\ntcp = \"h:1\"\n");
        assert!(e.starts_with("f.toml:3: key `attitude.tcp`"), "{e}");
    }

    #[test]
    fn bad_addresses_and_stray_keys_are_refused() {
        for (text, want) in [
            (
                "[gyro]\nudp = \"nohost\"\n",
                "f.toml:2: key `gyro.udp`: `nohost` is not ADDR:PORT",
            ),
            (
                "[gyro]\nudp = \"0.0.0.0:0\"\n",
                "key `gyro.udp`: `0.0.0.0:0`: port 0",
            ),
            (
                "[gyro]\nudp = \"0.0.0.0:1\"\ngroup = \"10.0.0.1\"\n",
                "f.toml:3: key `gyro.group`",
            ),
            (
                "[gyro]\nudp = \"0.0.0.0:1\"\ninterface = \"1.2.3.4\"\n",
                "key `gyro.interface`",
            ),
            (
                "[gyro]\nudp = \"0.0.0.0:1\"\nallow = [\"x\"]\n",
                "f.toml:3: key `gyro.allow`: `x`",
            ),
            (
                "[gyro]\nport = \"/dev/x\"\nallow = [\"1.2.3.4\"]\n",
                "key `gyro.allow`: `allow` is for a udp input",
            ),
            (
                "[gyro]\ntcp = \"host\"\n",
                "key `gyro.tcp`: `host` is not HOST:PORT",
            ),
        ] {
            let e = err(text);
            assert!(e.contains(want), "{text:?}: {e}");
        }
    }

    #[test]
    fn one_address_for_two_inputs_is_refused() {
        let e = err("[gyro]\nudp = \"0.0.0.0:10110\"\n[attitude]\nudp = \"127.0.0.1:10110\"\n");
        assert!(
            e.starts_with("f.toml:4: key `attitude.udp`: udp port 10110 is the same as gyro.udp"),
            "{e}"
        );
        let e = err("[gyro]\ntcp = \"h:1\"\n[attitude]\ntcp = \"h:1\"\n");
        assert!(
            e.contains("key `attitude.tcp`: tcp `h:1` is the same as gyro.tcp"),
            "{e}"
        );
        // Different ports, or one address and a group on another port: fine.
        let ok = "[gyro]\nudp = \"127.0.0.1:10110\"\n[attitude]\nudp = \"127.0.0.1:10111\"\n\
                  group = \"239.192.0.1\"\ninterface = \"127.0.0.1\"\nallow = [\"127.0.0.1\"]\n";
        let c = Config::parse(ok, Path::new("f.toml")).unwrap();
        let (g, a) = (c.gyro_sources(), c.attitude_sources());
        let [g, a] = [g[0].clone(), a[0].clone()];
        assert_eq!(g.unwrap().describe(), "udp 127.0.0.1:10110");
        assert_eq!(a.unwrap().describe(), "udp 239.192.0.1 on 127.0.0.1:10111");
    }
}
