//! `spillsense serve DIR`: a run directory on a map in the browser, for a responder.
//!
//! One page (embedded, [`assets`]) shows the field (`ĉ`, its standard error
//! `sqrt(diag P₃)`, and for simulated runs the true `c` and `χ₃`) as a heat map, the
//! UAVs with trails and their current plans (the next `N_H` areas), the sources and
//! their tracks, a time slider, and the time series (`θ̂ᵢ ± 2σ`, `‖θ − θ̂‖`,
//! `‖c − ĉ‖`, plan status and solve time). It reads only the run directory
//! ([`run_dir`]) and polls it for changes ([`events`]), so a process that writes the
//! directory while it runs (the `live` command) drives the page.
//!
//! The door: [`spawn`] starts the server on its own thread with its own tokio runtime
//! and returns a [`ServerHandle`] (the bound address; the server stops when it is
//! dropped); [`serve_blocking`] is what the CLI runs.
mod api;
mod assets;
mod events;
mod map;
mod run_dir;
mod snapshot;

pub use map::{coastline_lines, graticule, Graticule, Gridline};
pub use run_dir::{load, PlanRow, RunData, Series, StrategyData};

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};

use axum::routing::get;
use axum::Router;
use tokio::sync::watch;

/// How to serve.
#[derive(Clone, Debug)]
pub struct ServeSettings {
    /// Where to listen; 127.0.0.1 unless told otherwise (port 0: any free port).
    pub addr: SocketAddr,
    /// A GeoJSON file (`[lon, lat]`, WGS84) drawn over a georeferenced run.
    pub coastline: Option<PathBuf>,
}

impl Default for ServeSettings {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            coastline: None,
        }
    }
}

/// Why the server did not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("{0}")]
    RunDir(String),
    #[error(
        "{dir}: no <strategy>/timeseries.csv: not the output folder of `run`, `compare` or `live`"
    )]
    Empty { dir: PathBuf },
    #[error("--coastline {path}: {reason}")]
    Coastline { path: PathBuf, reason: String },
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        source: std::io::Error,
    },
    #[error("starting the server: {0}")]
    Runtime(std::io::Error),
}

/// What the handlers share: the run (replaced whole on a reload), its version, the
/// coastline and the shutdown signal.
pub(crate) struct Shared {
    data: RwLock<Arc<RunData>>,
    version: watch::Sender<u64>,
    reload_error: RwLock<Option<String>>,
    coastline: Option<Vec<Vec<[f64; 2]>>>,
    shutdown: watch::Receiver<bool>,
}

impl Shared {
    pub(crate) fn data(&self) -> Arc<RunData> {
        match self.data.read() {
            Ok(d) => d.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }

    pub(crate) fn replace(&self, data: RunData) {
        match self.data.write() {
            Ok(mut d) => *d = Arc::new(data),
            Err(p) => *p.into_inner() = Arc::new(data),
        }
        self.set_reload_error(None);
        self.version.send_modify(|v| *v += 1);
    }

    pub(crate) fn version(&self) -> u64 {
        *self.version.borrow()
    }

    pub(crate) fn version_rx(&self) -> watch::Receiver<u64> {
        self.version.subscribe()
    }

    pub(crate) fn reload_error(&self) -> Option<String> {
        self.reload_error.read().ok().and_then(|e| e.clone())
    }

    pub(crate) fn set_reload_error(&self, e: Option<String>) {
        if let Ok(mut r) = self.reload_error.write() {
            *r = e;
        }
    }

    /// A reload failed: keep the data, tell the pages (they show the error).
    pub(crate) fn reload_failed(&self, e: String) {
        self.set_reload_error(Some(e));
        self.version.send_modify(|v| *v += 1);
    }
}

/// A running server; dropping it shuts the server down and joins its thread.
pub struct ServerHandle {
    addr: SocketAddr,
    stop: Option<watch::Sender<bool>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl ServerHandle {
    /// The address the server listens on (the real port when 0 was asked).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `http://ADDR/`.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Block until the server stops (it stops only when the handle is dropped, so
    /// this waits for the process to end).
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for ServerHandle {
    fn drop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(true);
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn router(sh: Arc<Shared>) -> Router {
    Router::new()
        .route("/", get(assets::index))
        .route("/index.html", get(assets::index))
        .route("/app.js", get(assets::app_js))
        .route("/charts.js", get(assets::charts_js))
        .route("/style.css", get(assets::style_css))
        .route("/api/meta", get(api::meta))
        .route("/api/state", get(api::state))
        .route("/api/series", get(api::series))
        .route("/api/coastline", get(api::coastline))
        .route("/api/snapshot.png", get(snapshot::snapshot))
        .route("/api/events", get(events::events))
        .fallback(api::not_found)
        .with_state(sh)
}

fn read_coastline(path: &Path, data: &RunData) -> Result<Vec<Vec<[f64; 2]>>, ServeError> {
    let err = |reason: String| ServeError::Coastline {
        path: path.to_path_buf(),
        reason,
    };
    let geo = data
        .strategies
        .iter()
        .find_map(|s| s.fields.geo.clone())
        .ok_or_else(|| err("the run is not georeferenced (no [geo] in its scenario)".into()))?;
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    let doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
    let frame = crate::geo::LocalFrame::new(geo.origin[0], geo.origin[1], geo.rotation_deg);
    coastline_lines(&doc, &frame).map_err(err)
}

/// Start serving `dir` on a thread of its own; returns once the address is bound.
/// An empty directory is allowed (a `live` run that has not written yet): the page
/// fills when the files appear.
pub fn spawn(dir: PathBuf, settings: ServeSettings) -> Result<ServerHandle, ServeError> {
    let root = run_dir::canonical_dir(&dir).map_err(ServeError::RunDir)?;
    let seen = run_dir::fingerprint(&root);
    let data = load(&root).map_err(ServeError::RunDir)?;
    let coastline = match &settings.coastline {
        Some(p) => Some(read_coastline(p, &data)?),
        None => None,
    };
    let listener =
        std::net::TcpListener::bind(settings.addr).map_err(|source| ServeError::Bind {
            addr: settings.addr,
            source,
        })?;
    listener
        .set_nonblocking(true)
        .map_err(ServeError::Runtime)?;
    let addr = listener.local_addr().map_err(ServeError::Runtime)?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .map_err(ServeError::Runtime)?;
    let (stop, shutdown) = watch::channel(false);
    let sh = Arc::new(Shared {
        data: RwLock::new(Arc::new(data)),
        version: watch::channel(0).0,
        reload_error: RwLock::new(None),
        coastline,
        shutdown: shutdown.clone(),
    });
    let thread = std::thread::Builder::new()
        .name("spillsense-serve".into())
        .spawn(move || {
            rt.block_on(async move {
                let Ok(listener) = tokio::net::TcpListener::from_std(listener) else {
                    return;
                };
                tokio::spawn(events::watch_run_dir(sh.clone(), seen));
                let mut stopped = shutdown.clone();
                let server = axum::serve(listener, router(sh)).with_graceful_shutdown(async move {
                    let _ = stopped.wait_for(|s| *s).await;
                });
                let mut grace = shutdown;
                // Open connections get 2 s to finish after the signal, then are dropped.
                tokio::select! {
                    _ = server => {}
                    _ = async {
                        let _ = grace.wait_for(|s| *s).await;
                        tokio::time::sleep(std::time::Duration::from_secs(2)).await;
                    } => {}
                }
            });
        })
        .map_err(ServeError::Runtime)?;
    Ok(ServerHandle {
        addr,
        stop: Some(stop),
        thread: Some(thread),
    })
}

/// What `spillsense serve DIR` runs: refuses a directory without any strategy,
/// calls `ready` with the handle once listening, then serves until the process ends.
pub fn serve_blocking(
    dir: PathBuf,
    settings: ServeSettings,
    ready: impl FnOnce(&ServerHandle),
) -> Result<(), ServeError> {
    let root = run_dir::canonical_dir(&dir).map_err(ServeError::RunDir)?;
    if run_dir::strategy_dirs(&root)
        .map_err(ServeError::RunDir)?
        .is_empty()
    {
        return Err(ServeError::Empty { dir });
    }
    let h = spawn(root, settings)?;
    ready(&h);
    h.wait();
    Ok(())
}
