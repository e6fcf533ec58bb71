//! The page: summary numbers, the figures inline (so `index.html` alone is the report, offline),
//! and the daily fits as the paper's Table 2.

use super::svg::esc;
use super::{share, source_colour, Collected, Extra};
use crate::cli::fit::{format_latitude, DayFit};
use crate::engine::Source;
use crate::time::{date_string, day_of, day_of_year, iso_string, Micros, MICROS_PER_DAY};
use std::fmt::Write;

const STYLE: &str = "body{font-family:sans-serif;margin:24px;color:#222;max-width:960px}\
h1{font-size:22px;margin:0 0 6px}h2{font-size:17px;margin:26px 0 8px;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}\
th{background:#eee}td.l,th.l{text-align:left}pre{font-size:12px;background:#f6f6f6;padding:8px;white-space:pre-wrap}\
.sw{display:inline-block;width:10px;height:10px;margin-right:4px}.note{font-size:12px;color:#555}";

/// `1 UTC day`, `2 UTC days`.
pub fn counted(n: i64, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// The length of the logs as one would say it: minutes under an hour, hours to two days
/// (`26.0 h`), then days with the hours beside them.
pub fn span_text(us: Micros) -> String {
    let h = us as f64 / 3.6e9;
    if h < 1.0 {
        format!("{:.0} min", us as f64 / 6e7)
    } else if h < 48.0 {
        format!("{h:.1} h")
    } else {
        format!("{:.1} days, {h:.0} h", h / 24.0)
    }
}

/// Table 2 as an HTML table (a fragment).
pub fn table2(days: &[DayFit]) -> String {
    let mut o = String::new();
    o.push_str("<table><tr><th>day</th><th class=\"l\">date</th><th>noon latitude</th><th>Θm (°)</th><th>Θi (°)</th><th>form</th><th>good steps</th><th>rms (°)</th><th class=\"l\">comment</th></tr>");
    for r in days {
        let doy = day_of_year(r.day * MICROS_PER_DAY);
        let lat = r.noon_latitude.map(format_latitude).unwrap_or_default();
        let _ = write!(
            o,
            "<tr><td>{doy}</td><td class=\"l\">{}</td><td>{}</td>",
            date_string(r.day),
            esc(&lat)
        );
        match &r.fit {
            Some(f) => {
                let _ = write!(
                    o,
                    "<td>{:.2}</td><td>{:.2}</td><td>{}</td><td>{}</td><td>{:.3}</td><td class=\"l\">{}</td></tr>",
                    f.model.theta_m,
                    f.model.theta_i,
                    f.model.form.as_str(),
                    f.steps,
                    f.rms,
                    esc(&f.comment)
                );
            }
            None => o.push_str("<td></td><td></td><td></td><td>0</td><td></td><td class=\"l\">no good steps</td></tr>"),
        }
    }
    o.push_str("</table>");
    o
}

/// A page of its own around a fragment.
pub fn standalone(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{t}</title><style>{STYLE}</style></head><body><h1>{t}</h1>{body}</body></html>\n",
        t = esc(title)
    )
}

pub fn index(
    c: &Collected,
    days: &[DayFit],
    fig4: &str,
    fig6: &str,
    xtrack: Option<&str>,
    table: &str,
    extra: &Extra,
) -> String {
    let mut b = String::new();
    let title = extra
        .title
        .clone()
        .unwrap_or_else(|| "gyrofix report".into());
    let _ = write!(b, "<h1>{}</h1>", esc(&title));
    if let (Some(a), Some(z)) = (c.first, c.last) {
        let n = day_of(z) - day_of(a) + 1;
        let _ = write!(
            b,
            "<p class=\"note\">{} to {} UTC ({}, {} {}). Made by gyrofix {}.</p>",
            &iso_string(a)[..19],
            &iso_string(z)[..19],
            span_text(z - a),
            if n == 1 { "on" } else { "across" },
            counted(n, "UTC day", "UTC days"),
            env!("CARGO_PKG_VERSION")
        );
    }
    for (head, text) in &extra.sections {
        let _ = write!(b, "<h2>{}</h2><pre>{}</pre>", esc(head), esc(text));
    }
    b.push_str("<h2>Summary</h2><table>");
    let row = |b: &mut String, k: &str, v: String| {
        let _ = write!(
            b,
            "<tr><th class=\"l\">{}</th><td class=\"l\">{}</td></tr>",
            esc(k),
            v
        );
    };
    let s = &c.stats;
    row(&mut b, "gyro lines read", s.gyro_lines.to_string());
    row(&mut b, "gyro headings corrected", c.rows.to_string());
    let mut sources = String::new();
    for s in [Source::Gps, Source::Estimator, Source::Model, Source::None] {
        let p = share(c, s);
        if p > 0.0 {
            let _ = write!(
                sources,
                "<span class=\"sw\" style=\"background:{}\"></span>{} {p:.1} %&nbsp;&nbsp; ",
                source_colour(s),
                s.as_str()
            );
        }
    }
    row(&mut b, "correction of the gyro headings from", sources);
    row(&mut b, "attitude lines read", s.attitude_lines.to_string());
    row(
        &mut b,
        "GPS headings in the attitude records",
        s.attitude_records.to_string(),
    );
    row(
        &mut b,
        "GPS headings paired with the gyro",
        s.pairs.to_string(),
    );
    row(
        &mut b,
        "pairs accepted (passed every screen)",
        s.pairs_accepted.to_string(),
    );
    row(
        &mut b,
        "good GPS steps (runs of accepted pairs, what the fits use)",
        c.good_steps.to_string(),
    );
    match c.accepted_mean_sd {
        Some((m, sd)) => {
            row(
                &mut b,
                "mean of the accepted GPS − gyro pairs",
                format!("{m:.3}°"),
            );
            row(
                &mut b,
                "standard deviation of the accepted GPS − gyro pairs",
                format!("{sd:.3}°"),
            );
        }
        None => row(
            &mut b,
            "mean of the accepted GPS − gyro pairs",
            "none accepted".into(),
        ),
    }
    row(
        &mut b,
        "gyro lag behind the GPS",
        format!("{:.2} s", c.lag_s),
    );
    row(
        &mut b,
        "real-time model at the end of the log",
        real_time_model(c),
    );
    match days
        .iter()
        .rev()
        .find_map(|r| r.fit.as_ref().map(|f| (r.day, f)))
    {
        Some((day, f)) => row(
            &mut b,
            &format!("fit of the steps of {} (Table 2)", date_string(day)),
            format!(
                "{} form, Θm {:.2}°, Θi {:.2}° ({})",
                f.model.form.as_str(),
                f.model.theta_m,
                f.model.theta_i,
                if f.comment.is_empty() {
                    "both from the day's headings".into()
                } else {
                    esc(&f.comment)
                }
            ),
        ),
        None => row(
            &mut b,
            "fit of the steps of a day (Table 2)",
            "none: no day has good steps".into(),
        ),
    }
    if c.rows_with_speed > 0 {
        let (mut n, mut s2, mut mx) = (0u64, 0.0, 0.0f64);
        for (_, bk) in c.series.iter() {
            if let Some(m) = bk.mean_xtrack() {
                n += 1;
                s2 += m * m;
                mx = mx.max(bk.max_xtrack.abs()).max(bk.min_xtrack.abs());
            }
        }
        if n > 0 {
            row(
                &mut b,
                "raw gyro cross-track error",
                format!(
                    "RMS {:.1} cm/s (of the per-point means), largest {:.1} cm/s",
                    (s2 / n as f64).sqrt(),
                    mx
                ),
            );
        }
    }
    if !s.rejected.is_empty() {
        let mut why: Vec<(&&str, &u64)> = s.rejected.iter().collect();
        why.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        let text: Vec<String> = why.iter().map(|(k, n)| format!("{k} {n}")).collect();
        row(
            &mut b,
            "lines, records and pairs rejected, by reason",
            esc(&text.join(", ")),
        );
    }
    row(
        &mut b,
        "sentences ignored (of kinds gyrofix does not use)",
        s.ignored.to_string(),
    );
    if c.bad_log_lines > 0 {
        row(
            &mut b,
            "log lines without a timestamp",
            c.bad_log_lines.to_string(),
        );
    }
    b.push_str("</table>");
    b.push_str("<h2>Correction against heading (Fig. 4)</h2>");
    b.push_str(fig4);
    b.push_str("<h2>Correction against time (Fig. 6)</h2>");
    b.push_str(fig6);
    if let Some(x) = xtrack {
        b.push_str("<h2>Cross-track velocity error</h2>");
        b.push_str(x);
    }
    b.push_str("<h2>Timing: the lag, the GPS's latency and the lead</h2>");
    b.push_str(&super::timing::figure(&c.timing));
    b.push_str("<h2>Daily fits (Table 2)</h2>");
    b.push_str(table);
    b.push_str("<p class=\"note\">Θm: correction at heading 0°; Θi: at 180°. cos form (Θm − Θi)·|cos(h/2)| + Θi, sin form (Θi − Θm)·|sin(h/2)| + Θm (Griffiths 1994, eq. 2). A parameter the day's headings do not constrain keeps the previous day's value, or without one the flat fit (Θm = Θi). The summary's real-time model is another fit: the engine's own, refitted as steps arrive over its window of recent steps, and used away from GPS only once the headings have constrained both parameters.</p>");
    standalone_body(&title, &b)
}

/// The engine's model at the end, or why it has none in use.
fn real_time_model(c: &Collected) -> String {
    if let Some(m) = c.final_model {
        return format!(
            "{} form, Θm {:.2}°, Θi {:.2}° (the engine's, fitted over its window of recent steps; corrects away from GPS)",
            m.form.as_str(),
            m.theta_m,
            m.theta_i
        );
    }
    let mut t = String::from(
        "none in use: the engine does not correct from a model until both Θm and Θi are constrained by the headings sailed",
    );
    match &c.last_engine_fit {
        Some(r) => {
            let _ = write!(
                t,
                "; its last fit ({} UTC, {} steps): {} form, Θm {:.2}°, Θi {:.2}°{}",
                &iso_string(r.at)[..16].replace('T', " "),
                r.fit.steps,
                r.fit.model.form.as_str(),
                r.fit.model.theta_m,
                r.fit.model.theta_i,
                if r.fit.comment.is_empty() {
                    String::new()
                } else {
                    format!(", {}", r.fit.comment)
                }
            );
        }
        None => t.push_str("; it has made no fit"),
    }
    esc(&t)
}

fn standalone_body(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>{body}</body></html>\n",
        esc(title)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_and_days_read_as_english() {
        assert_eq!(counted(1, "UTC day", "UTC days"), "1 UTC day");
        assert_eq!(counted(2, "UTC day", "UTC days"), "2 UTC days");
        let h = 3_600_000_000;
        assert_eq!(span_text(45 * 60_000_000), "45 min");
        assert_eq!(span_text(6 * h - 1_000_000), "6.0 h");
        assert_eq!(span_text(26 * h), "26.0 h");
        assert_eq!(span_text(77 * h), "3.2 days, 77 h");
    }
}
