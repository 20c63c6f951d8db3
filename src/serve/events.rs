//! Live updates: every [`POLL`] the run directory's files are stat'ed (modification
//! time and length, [`super::run_dir::fingerprint`]); when any changed, the run is
//! read again (or, if that fails, the last good state is kept and `reload_error` in
//! `/api/meta` says why) and `/api/events` (Server-Sent Events) sends `event: update` with
//! `{"version": n}`. Any process that writes the run directory atomically (rename
//! into place, as every writer of this crate does) drives the page this way.
use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::State;
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::{self, Stream};

use super::run_dir::{fingerprint, load_since, Fingerprint};
use super::Shared;

/// The polling interval of the run directory.
pub const POLL: Duration = Duration::from_millis(250);

/// Poll the run directory until shutdown; reload on a change. `last` is the
/// fingerprint taken before the data the server holds was read, so a change between
/// that read and this task's start is not missed.
pub async fn watch_run_dir(sh: Arc<Shared>, mut last: Fingerprint) {
    let mut shutdown = sh.shutdown.clone();
    let dir = sh.data().dir.clone();
    loop {
        tokio::select! {
            _ = tokio::time::sleep(POLL) => {}
            _ = shutdown.changed() => return,
        }
        let d = dir.clone();
        let Ok(now) = tokio::task::spawn_blocking(move || fingerprint(&d)).await else {
            continue;
        };
        if now == last {
            continue;
        }
        last = now;
        let (d, prev) = (dir.clone(), sh.data());
        match tokio::task::spawn_blocking(move || load_since(&d, Some(&prev))).await {
            Ok(Ok(data)) => sh.replace(data),
            // A writer between two files, or a broken file: keep what we had, say why.
            Ok(Err(e)) => sh.reload_failed(e),
            Err(e) => sh.reload_failed(e.to_string()),
        }
    }
}

/// `/api/events`: `event: update` after every reload, `event: hello` first; a
/// keep-alive comment every 15 s. The stream ends when the server shuts down.
pub async fn events(
    State(sh): State<Arc<Shared>>,
) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let rx = sh.version_rx();
    let shutdown = sh.shutdown.clone();
    let first = Event::default()
        .event("hello")
        .data(format!("{{\"version\":{}}}", *rx.borrow()));
    let updates = stream::unfold((rx, shutdown), |(mut rx, mut shutdown)| async move {
        tokio::select! {
            r = rx.changed() => {
                r.ok()?;
                let v = *rx.borrow_and_update();
                let ev = Event::default().event("update").data(format!("{{\"version\":{v}}}"));
                Some((Ok(ev), (rx, shutdown)))
            }
            _ = shutdown.changed() => None,
        }
    });
    let s = futures_util::StreamExt::chain(stream::once(async move { Ok(first) }), updates);
    Sse::new(s).keep_alive(KeepAlive::new().interval(Duration::from_secs(15)))
}
