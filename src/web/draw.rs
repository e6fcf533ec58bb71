//! The page's plots as the server draws them: from the cache when no point was added since, else
//! from the window's points merged into at most [`series::COLUMNS`] columns, in scratch buffers
//! reused from draw to draw, after a warm-up at start on the busiest day the ring can hold, so
//! that the web thread's memory does not grow as the window fills.

use super::series::{self, Point, Step};
use super::{heavy, plot, reply, Body, Shared, WINDOWS};
use bytes::Bytes;
use hyper::{Response, StatusCode};
use std::sync::atomic::Ordering::Relaxed;
use std::sync::Arc;

pub(super) async fn plot_svg(
    shared: &Arc<Shared>,
    name: &'static str,
    hours: u32,
) -> Response<Body> {
    const SVG: &str = "image/svg+xml";
    let generation = shared.generation.load(Relaxed);
    let cached = shared
        .plots
        .lock()
        .ok()
        .and_then(|p| p.get(&(name, hours)).cloned());
    if let Some((g, svg)) = &cached {
        if *g == generation {
            return reply(StatusCode::OK, SVG, svg.clone());
        }
    }
    let s = shared.clone();
    let drawn = heavy(move || {
        let svg = draw(&s, name, hours);
        if let Ok(mut p) = s.plots.lock() {
            p.insert((name, hours), (generation, svg.clone()));
        }
        svg
    });
    reply(StatusCode::OK, SVG, drawn)
}

/// Draws plot `name` over the last `hours`, from the window's points merged into at most
/// [`series::COLUMNS`] columns (in the scratch buffers, reused from draw to draw).
pub(super) fn draw(s: &Shared, name: &'static str, hours: u32) -> Bytes {
    let now = s.clock.utc() as f64 / 1e6;
    let window = hours as f64 * 3600.0;
    let t0 = now - window;
    let Ok(mut scratch) = s.scratch.lock() else {
        return Bytes::new();
    };
    let Scratch { points, steps } = &mut *scratch;
    let step_s = match s.series.lock() {
        Ok(series) => {
            if name == "fig4" {
                points.clear();
                series.steps_since(t0, steps);
                series::BUCKET_S as f64
            } else {
                steps.clear();
                series.columns(t0, window / series::COLUMNS as f64, points)
            }
        }
        Err(_) => return Bytes::new(),
    };
    // A daemon up for less than the window: the axis starts at its first point (ten minutes
    // at least), not hours of nothing before it.
    let first = points.iter().map(|p| p.t).fold(f64::INFINITY, f64::min);
    let t0 = if name == "fig4" {
        t0
    } else {
        t0.max((first - step_s).min(now - 600.0))
    };
    let snap = s.snapshots.borrow().clone();
    let m = &snap.model;
    let input = plot::Input {
        points,
        step_s,
        steps,
        t0,
        t1: now,
        model: plot::model(&m.form, m.theta_m, m.theta_i),
    };
    Bytes::from(plot::draw(name, &input).unwrap_or_default())
}

/// Draws every plot once from the busiest series the ring can hold, then empties the ring and
/// the cache: the ring's pages and the largest drawings are behind the server before the
/// first page asks, so that its memory is flat from then on.
pub(super) fn warm_up(s: &Shared) {
    let now = s.clock.utc() as f64 / 1e6;
    if let Ok(mut series) = s.series.lock() {
        series.fill_busiest(now);
    }
    for name in plot::NAMES {
        for h in WINDOWS {
            std::hint::black_box(draw(s, name, h));
        }
    }
    if let Ok(mut series) = s.series.lock() {
        series.clear();
    }
}

/// The buffers a drawing gathers its points and steps in.
pub(super) struct Scratch {
    pub(super) points: Vec<Point>,
    pub(super) steps: Vec<Step>,
}
