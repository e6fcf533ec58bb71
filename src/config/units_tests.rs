//! The tests of several gyros and attitude receivers: the two ways of writing them, their
//! names, their sources across entries, their bounds, and the fleet they make.

use super::*;

fn parse(s: &str) -> Result<Config, ConfigError> {
    Config::parse(s, Path::new("f.toml"))
}

fn err(s: &str) -> String {
    parse(s).unwrap_err().to_string()
}

fn names(c: &Config) -> (Vec<&str>, Vec<&str>) {
    (
        c.gyro.iter().map(|g| g.name.as_str()).collect(),
        c.attitude.iter().map(|a| a.name.as_str()).collect(),
    )
}

/// Two gyros and two receivers, the second of each on the network.
const FLEET: &str = "\
[[gyro]]
name = \"sperry\"
port = \"/dev/ttyS0\"
[[gyro]]
name = \"raytheon\"
udp = \"0.0.0.0:10110\"
allow_missing_checksum = true

[[attitude]]
name = \"posmv\"
port = \"/dev/ttyS1\"
format = \"posmv\"
[[attitude]]
name = \"seapath\"
tcp = \"10.0.0.5:4001\"
format = \"seapath\"

[policy]
stale_after = \"3s\"
hold = \"2min\"
";

#[test]
fn one_table_and_an_array_of_tables_both_load() {
    let one = parse("[gyro]\nport = \"/dev/ttyS0\"\n[attitude]\nbaud = 9600\n").unwrap();
    assert_eq!(one.gyro.len(), 1);
    assert_eq!(one.gyro[0].port, Some(PathBuf::from("/dev/ttyS0")));
    assert_eq!(one.attitude[0].baud, 9600);
    assert_eq!(
        (one.gyro_tables(), one.attitude_tables()),
        (vec!["gyro".to_string()], vec!["attitude".to_string()])
    );
    // The single table is the default entry with its keys set: the file as before.
    let mut expect = Config::default();
    expect.gyro[0].port = Some(PathBuf::from("/dev/ttyS0"));
    expect.attitude[0].baud = 9600;
    assert_eq!(one, expect);

    let c = parse(FLEET).unwrap();
    assert_eq!(
        names(&c),
        (vec!["sperry", "raytheon"], vec!["posmv", "seapath"])
    );
    assert_eq!(c.gyro_tables(), ["gyro[0]", "gyro[1]"]);
    assert_eq!(c.attitude_tables(), ["attitude[0]", "attitude[1]"]);
    assert!(c.gyro[1].allow_missing_checksum && !c.gyro[0].allow_missing_checksum);
    assert_eq!(c.attitude[1].format, AttitudeFormat::Seapath);
    // One [[gyro]] is an array of one: its keys are gyro[0].x, as serde's are.
    let c = parse("[[gyro]]\nport = \"/dev/ttyS0\"\n").unwrap();
    assert_eq!(
        (c.gyro.len(), c.gyro_tables()),
        (1, vec!["gyro[0]".to_string()])
    );
    // Inline tables too.
    let c = parse("gyro = [{ port = \"/dev/a\" }, { tcp = \"h:1\" }]\n").unwrap();
    assert_eq!(names(&c).0, ["gyro", "gyro2"]);
}

#[test]
fn unnamed_entries_get_the_default_names() {
    let c = parse(
        "[[gyro]]\nport = \"/dev/a\"\n[[gyro]]\nport = \"/dev/b\"\n[[gyro]]\nport = \"/dev/c\"\n\
                   [[attitude]]\nport = \"/dev/d\"\n[[attitude]]\nport = \"/dev/e\"\n",
    )
    .unwrap();
    assert_eq!(
        names(&c),
        (
            vec!["gyro", "gyro2", "gyro3"],
            vec!["attitude", "attitude2"]
        )
    );
    // A name given to one leaves the others theirs by position.
    let c = parse("[[gyro]]\nport = \"/dev/a\"\n[[gyro]]\nname = \"aft\"\nport = \"/dev/b\"\n[[gyro]]\nport = \"/dev/c\"\n").unwrap();
    assert_eq!(names(&c).0, ["gyro", "aft", "gyro3"]);
    assert_eq!(names(&parse("").unwrap()), (vec!["gyro"], vec!["attitude"]));
    assert_eq!(
        names(&parse("[gyro]\n[attitude]\n").unwrap()),
        (vec!["gyro"], vec!["attitude"])
    );
}

#[test]
fn a_name_used_twice_is_refused_with_file_line_and_key() {
    assert_eq!(
        err("[[gyro]]\nname = \"fwd\"\nport = \"/dev/a\"\n[[gyro]]\nport = \"/dev/b\"\nname = \"fwd\"\n"),
        "f.toml:6: key `gyro[1].name`: `fwd` is already the name of gyro[0]: each gyro and \
         attitude receiver needs a name of its own (it names their raw log files, status and \
         journal lines)"
    );
    // Across the two kinds: one log directory.
    assert_eq!(
        err("[gyro]\nname = \"main\"\nport = \"/dev/a\"\n\n[attitude]\nport = \"/dev/b\"\nname = \"main\"\n"),
        "f.toml:7: key `attitude.name`: `main` is already the name of gyro: each gyro and \
         attitude receiver needs a name of its own (it names their raw log files, status and \
         journal lines)"
    );
    // A default name taken by a name given: the unnamed table's header line.
    assert_eq!(
        err("[[gyro]]\nname = \"gyro2\"\nport = \"/dev/a\"\n[[gyro]]\nport = \"/dev/b\"\n"),
        "f.toml:4: key `gyro[1].name`: `gyro2` is already the name of gyro[0]: each gyro and \
         attitude receiver needs a name of its own (it names their raw log files, status and \
         journal lines)"
    );
}

#[test]
fn a_name_that_is_no_file_name_is_refused() {
    const RULE: &str = "a name is 1 to 32 letters, digits, `-` or `_` (it names the raw log \
                        files, <name>-YYYY-MM-DD.log)";
    assert_eq!(
        err("[gyro]\nport = \"/dev/a\"\nname = \"fwd gyro\"\n"),
        format!("f.toml:3: key `gyro.name`: `fwd gyro` has ' ' in it: {RULE}")
    );
    assert_eq!(
        err("[[gyro]]\nport = \"/dev/a\"\n[[gyro]]\nport = \"/dev/b\"\nname = \"../x\"\n"),
        format!("f.toml:5: key `gyro[1].name`: `../x` has '.' in it: {RULE}")
    );
    assert_eq!(
        err("[[attitude]]\nname = \"\"\n"),
        format!("f.toml:2: key `attitude[0].name`: is empty: {RULE}; or leave the key out for the default")
    );
    let long = "g".repeat(33);
    assert_eq!(
        err(&format!("[gyro]\nname = \"{long}\"\n")),
        format!("f.toml:2: key `gyro.name`: `{long}` is 33 characters long: {RULE}")
    );
    assert_eq!(
        err("[gyro]\nname = \"gyro-é\"\n"),
        format!("f.toml:2: key `gyro.name`: `gyro-é` has 'é' in it: {RULE}")
    );
    assert_eq!(
        err("[gyro]\nname = 1\n"),
        "f.toml:2: key `gyro.name`: invalid type: integer `1`, expected a name in quotes"
    );
    // The longest and the plainest pass.
    let c = parse(&format!(
        "[gyro]\nname = \"{}\"\n[attitude]\nname = \"A-1_b\"\n",
        "g".repeat(32)
    ))
    .unwrap();
    assert_eq!(c.attitude[0].name, "A-1_b");
}

#[test]
fn an_empty_list_and_too_many_are_refused() {
    assert_eq!(
        err("gyro = []\n"),
        "f.toml:1: key `gyro`: at least one gyro: an empty list leaves the daemon nothing to \
         read (leave `gyro` out for the defaults)"
    );
    assert_eq!(
        err("\nattitude = []\n"),
        "f.toml:2: key `attitude`: at least one attitude: an empty list leaves the daemon \
         nothing to read (leave `attitude` out for the defaults)"
    );
    let nine: String = (0..9)
        .map(|i| format!("[[gyro]]\ntcp = \"h:{}\"\n", i + 1))
        .collect();
    assert_eq!(
        err(&nine),
        "f.toml:1: key `gyro`: 9 [[gyro]] tables: at most 8 (the daemon runs an engine for \
         every gyro and receiver pair)"
    );
    let eight: String = (0..8)
        .map(|i| format!("[[gyro]]\ntcp = \"h:{}\"\n", i + 1))
        .collect();
    assert_eq!(
        parse(&eight).unwrap().gyro.len(),
        crate::engine::fleet::MAX_UNITS
    );
}

#[test]
fn an_error_inside_an_array_names_the_entry_and_its_line() {
    assert_eq!(
        err("[[gyro]]\nport = \"/dev/a\"\n\n[[gyro]]\nport = \"/dev/b\"\nxyz = 1\n"),
        "f.toml:6: key `gyro[1].xyz`: unknown field `xyz`, expected one of `name`, `port`, \
         `baud`, `allow_missing_checksum`, `timeout`, `required`, `udp`, `group`, `interface`, \
         `allow`, `tcp`"
    );
    assert_eq!(
        err("[[gyro]]\nport = \"/dev/a\"\n[[gyro]]\nbaud = \"fast\"\n"),
        "f.toml:4: key `gyro[1].baud`: \"fast\" is text; give a whole number without quotes"
    );
    assert_eq!(
        err("[[attitude]]\n[[attitude]]\nformat = 3\n"),
        "f.toml:3: key `attitude[1].format`: 3 is a number; give a word in quotes: one of \
         \"auto\", \"ashtech\", \"posmv\", \"seapath\", \"hdt\", e.g. format = \"auto\""
    );
    assert_eq!(
        err("gyro = 3\n"),
        "f.toml:1: key `gyro`: 3 is a number; give a table: a [name] line, its keys on the \
         lines below, e.g. [gyro]"
    );
}

#[test]
fn every_entrys_own_bounds_are_checked_under_its_key() {
    assert_eq!(
        err("[[gyro]]\nport = \"/dev/a\"\n[[gyro]]\nport = \"/dev/b\"\nbaud = 0\n"),
        "f.toml:5: key `gyro[1].baud`: 0 is not a serial rate: between 50 and 4000000 \
         (usually 4800 to 115200)"
    );
    assert_eq!(
        err("[[attitude]]\nport = \"/dev/a\"\n[[attitude]]\nport = \"/dev/b\"\ntimeout = \"2h\"\n"),
        "f.toml:5: key `attitude[1].timeout`: 2h is longer than 1h: a line silent this long \
         is reopened, and a port that stopped delivering (a stuck adapter) would go that long \
         without"
    );
    assert_eq!(
        err("[[gyro]]\nport = \"/dev/a\"\n[[gyro]]\nport = \"\"\n"),
        "f.toml:4: key `gyro[1].port`: is empty: name the device (/dev/serial/by-id/...), or \
         leave the key out"
    );
}

#[test]
fn one_source_for_two_entries_is_refused_with_the_seconds_key() {
    assert_eq!(
        err("[[gyro]]\nudp = \"0.0.0.0:10110\"\n[[gyro]]\nudp = \"127.0.0.1:10110\"\n"),
        "f.toml:4: key `gyro[1].udp`: udp port 10110 is the same as gyro[0].udp: one source \
         per input, or two tasks split its sentences"
    );
    // A gyro and the second receiver.
    assert_eq!(
        err("[gyro]\nudp = \"0.0.0.0:10110\"\n[[attitude]]\nport = \"/dev/a\"\n[[attitude]]\nudp = \"0.0.0.0:10110\"\n"),
        "f.toml:6: key `attitude[1].udp`: udp port 10110 is the same as gyro.udp: one source \
         per input, or two tasks split its sentences"
    );
    assert_eq!(
        err("[[attitude]]\ntcp = \"h:1\"\n[[attitude]]\ntcp = \"h:1\"\n"),
        "f.toml:4: key `attitude[1].tcp`: tcp `h:1` is the same as attitude[0].tcp: one \
         source per input, or two tasks split its sentences"
    );
    assert_eq!(
        err("[[gyro]]\nport = \"/dev/a\"\n[[gyro]]\nport = \"/dev/b\"\ntcp = \"a:1\"\n"),
        "f.toml:5: key `gyro[1].tcp`: gyro[1] has both `port` and `tcp`: an input reads \
         exactly one source (port, udp or tcp)"
    );
}

#[test]
fn a_later_entry_without_a_source_is_refused() {
    assert_eq!(
        err("[[gyro]]\nport = \"/dev/a\"\n[[gyro]]\nname = \"aft\"\n"),
        "f.toml:3: key `gyro[1].port`: gyro[1] has no `port`, `udp` or `tcp`: every gyro \
         after the first reads a line of its own (or leave the table out)"
    );
    assert_eq!(
        err("[[attitude]]\n[[attitude]]\n"),
        "f.toml:2: key `attitude[1].port`: attitude[1] has no `port`, `udp` or `tcp`: every \
         attitude receiver after the first reads a line of its own (or leave the table out)"
    );
    // The primary pair's are the preflight's (replay needs no port).
    parse("[[gyro]]\n[[attitude]]\n").unwrap();
}

#[test]
fn sources_and_keys_come_in_the_files_order() {
    let c = parse(FLEET).unwrap();
    let tables: Vec<String> = c.input_keys().into_iter().map(|k| k.table).collect();
    assert_eq!(tables, ["gyro[0]", "gyro[1]", "attitude[0]", "attitude[1]"]);
    let describe = |s: Vec<Option<Source>>| -> Vec<String> {
        s.into_iter().map(|s| s.unwrap().describe()).collect()
    };
    assert_eq!(
        describe(c.gyro_sources()),
        ["/dev/ttyS0", "udp 0.0.0.0:10110"]
    );
    assert_eq!(
        describe(c.attitude_sources()),
        ["/dev/ttyS1", "tcp 10.0.0.5:4001"]
    );
    let one = Config::default();
    assert_eq!(
        (one.gyro_sources(), one.attitude_sources()),
        (vec![None], vec![None])
    );
}

#[test]
fn find_key_line_numbers_the_arrays() {
    let line = |k: &str| find_key_line(FLEET, k);
    assert_eq!(line("gyro[0].port"), Some(3));
    assert_eq!(line("gyro[1].udp"), Some(6));
    assert_eq!(
        line("gyro[1].baud"),
        Some(4),
        "a key not set: its table's header"
    );
    assert_eq!(line("attitude[1].format"), Some(16));
    assert_eq!(line("policy.hold"), Some(20));
    assert_eq!(line("gyro.port"), None, "no single [gyro] table here");
}

#[test]
fn hold_defaults_to_a_minute_and_is_bounded() {
    assert_eq!(Config::default().policy.hold, Dur::secs(60));
    assert_eq!(
        err("[policy]\nhold = \"500ms\"\n"),
        "f.toml:2: key `policy.hold`: 500ms is shorter than 1s: a preferred gyro is returned \
         to once it has been healthy this long, so a line that drops out and comes back would \
         move the output back and forth with it"
    );
    assert_eq!(
        err("[policy]\n\nhold = \"2h\"\n"),
        "f.toml:3: key `policy.hold`: 2h is longer than 1h: the output would stay on a gyro \
         further down the list for that long after the preferred one is back, which is no \
         longer a hold but a switch by hand"
    );
    for ok in ["1s", "1h"] {
        assert_eq!(
            parse(&format!("[policy]\nhold = \"{ok}\"\n"))
                .unwrap()
                .policy
                .hold
                .to_string(),
            ok
        );
    }
}

#[test]
fn the_fleet_carries_every_entry_and_the_policy() {
    use crate::engine::fleet::{GyroUnit, ReceiverUnit};
    let c = parse(FLEET).unwrap();
    let f = c.fleet_params();
    assert_eq!(
        f.gyros,
        [
            GyroUnit {
                name: "sperry".into(),
                allow_missing_checksum: false
            },
            GyroUnit {
                name: "raytheon".into(),
                allow_missing_checksum: true
            },
        ]
    );
    assert_eq!(
        f.receivers,
        [
            ReceiverUnit {
                name: "posmv".into(),
                format: AttitudeFormat::Posmv,
                allow_missing_checksum: false
            },
            ReceiverUnit {
                name: "seapath".into(),
                format: AttitudeFormat::Seapath,
                allow_missing_checksum: false
            },
        ]
    );
    assert_eq!((f.stale_after, f.hold), (3_000_000, 120_000_000));
    // The shared parameters are the primary pair's engine's.
    assert_eq!(f.engine, c.engine_params());
    assert_eq!(
        f.engine_params(1, 1).attitude_format,
        AttitudeFormat::Seapath
    );
    assert!(f.engine_params(1, 0).gyro_allow_missing_checksum);
    // The classic ship's fleet is the engine's own single fleet.
    let one = Config::default().fleet_params();
    let single = crate::engine::FleetParams::single(Config::default().engine_params());
    assert_eq!((one.gyros, one.receivers), (single.gyros, single.receivers));
    assert_eq!(
        (one.stale_after, one.hold),
        (single.stale_after, single.hold)
    );
}

/// The commented example in config/gyrofix.toml, uncommented, is a valid file.
#[test]
fn the_example_configs_fleet_is_valid() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/gyrofix.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let example: String = (text.lines())
        .skip_while(|l| *l != "#   [[gyro]]")
        .take_while(|l| l.starts_with('#'))
        .filter_map(|l| l.strip_prefix("#   "))
        .map(|l| format!("{l}\n"))
        .collect();
    let hold = example.lines().last().unwrap().to_string();
    let example = format!(
        "{}[policy]\n{hold}\n",
        &example[..example.len() - hold.len() - 1]
    );
    let c = parse(&example).unwrap();
    assert_eq!(
        names(&c),
        (vec!["sperry", "raytheon"], vec!["posmv", "seapath"])
    );
    assert_eq!(c.policy.hold, Dur::secs(60));
}
