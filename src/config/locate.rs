//! Where a key is in the file: the line an error points at, found from the text itself
//! because the TOML reader gives a span only for errors it finds while reading.

/// The dotted key set on 1-based `line` (`correction.step`, `output[1].queue`), from the table
/// headers above it; `None` when the line sets no key.
pub(super) fn key_at_line(text: &str, line: usize) -> Option<String> {
    let mut table = String::new();
    let mut headers = Headers::default();
    for (i, raw) in text.lines().enumerate() {
        let l = strip_comment(raw);
        if let Some(name) = headers.table(l) {
            table = name;
        } else if i + 1 == line {
            let (k, _) = l.split_once('=')?;
            let k = k.trim().trim_matches('"');
            return Some(if table.is_empty() {
                k.to_string()
            } else {
                format!("{table}.{k}")
            });
        }
        if i + 1 >= line {
            return None;
        }
    }
    None
}

/// The table headers met walking down a file, numbering the arrays of tables.
#[derive(Default)]
struct Headers {
    /// Each `[[name]]` met, and the index of its last table.
    arrays: Vec<(String, usize)>,
}

impl Headers {
    /// The table a header line (comment stripped) opens: `gyro` for `[gyro]`, `gyro[1]` for
    /// the second `[[gyro]]`; `None` for a line that is no header.
    fn table(&mut self, l: &str) -> Option<String> {
        if let Some(name) = l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            let name = name.trim();
            let n = match self.arrays.iter_mut().find(|(a, _)| a == name) {
                Some((_, n)) => {
                    *n += 1;
                    *n
                }
                None => {
                    self.arrays.push((name.to_string(), 0));
                    0
                }
            };
            return Some(format!("{name}[{n}]"));
        }
        let name = l.strip_prefix('[')?.strip_suffix(']')?;
        Some(name.trim().to_string())
    }
}

/// The key an "unknown field" message from serde names.
pub(super) fn unknown_field(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    Some(rest[..rest.find('`')?].to_string())
}

/// 1-based line of a byte offset.
pub(super) fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// A line without its comment, trimmed.
fn strip_comment(line: &str) -> &str {
    line.split('#').next().unwrap_or("").trim()
}

/// Line of `table.key` in the text, for errors found after parsing; the table's line when the
/// key is not set (it has its default). The `i`-th `[[name]]` table is `name[i]`, as in
/// `gyro[1].udp`.
pub(crate) fn find_key_line(text: &str, dotted: &str) -> Option<usize> {
    let (key, table) = key_and_table_lines(text, dotted);
    key.or(table)
}

/// Line of `table.key` in the text, if the file sets it.
pub(super) fn key_line(text: &str, dotted: &str) -> Option<usize> {
    key_and_table_lines(text, dotted).0
}

fn key_and_table_lines(text: &str, dotted: &str) -> (Option<usize>, Option<usize>) {
    let Some((table, key)) = dotted.rsplit_once('.') else {
        return (None, None);
    };
    let mut current = String::new();
    let mut table_line = None;
    let mut headers = Headers::default();
    for (i, raw) in text.lines().enumerate() {
        let l = strip_comment(raw);
        if let Some(name) = headers.table(l) {
            current = name;
            if current == table {
                table_line = Some(i + 1);
            }
        } else if current == table && l.split('=').next().map(str::trim) == Some(key) {
            return (Some(i + 1), table_line);
        }
    }
    (None, table_line)
}

/// Line of `key` in the `index`-th `[[array]]` table.
pub(super) fn find_array_key_line(
    text: &str,
    array: &str,
    index: usize,
    key: &str,
) -> Option<usize> {
    let header = format!("[[{array}]]");
    let mut seen: isize = -1;
    let mut header_line = None;
    for (i, raw) in text.lines().enumerate() {
        let l = strip_comment(raw);
        if l.starts_with('[') {
            if l.replace(' ', "") == header {
                seen += 1;
                if seen == index as isize {
                    header_line = Some(i + 1);
                }
            } else if seen == index as isize {
                break;
            }
        } else if seen == index as isize && l.split('=').next().map(str::trim) == Some(key) {
            return Some(i + 1);
        }
    }
    header_line
}
