//! The live demo's HTTP server (`spikelane serve`, README "Live demo"): one page, its assets
//! embedded in the binary, and a Server-Sent Events feed, on axum over tokio.
//!
//! - `GET /`: the page; `GET /app.js`: its script (both `serve/assets/`, embedded at compile
//!   time). Nothing else is fetched.
//! - `GET /events`: `text/event-stream`, every event a [`Hub`] publishes, in order; a new
//!   client first gets the hub's *sticky* events (the latest of each kind published so far).
//!
//! The server knows nothing of lane changes: whoever holds the [`Hub`] decides what the events
//! say. Publishing never waits for a client: each client reads from a bounded broadcast ring
//! ([`tokio::sync::broadcast`]); a client that falls more than the ring's capacity behind
//! loses the oldest events, which are counted ([`HubStats::dropped`]) and announced to it by a
//! `dropped` event. [`Hub::close`] ends every feed, so a graceful shutdown completes.

mod feed;
pub mod hub;
mod page;

pub use hub::{Event, Hub, HubStats};

use axum::Router;
use axum::routing::get;
use std::future::Future;
use std::sync::Arc;

/// The router: the page, its script and the feed.
pub fn router(hub: Arc<Hub>) -> Router {
    Router::new()
        .route("/", get(page::index))
        .route("/app.js", get(page::script))
        .route("/events", get(feed::events))
        .with_state(hub)
}

/// Serves [`router`] on `listener` until `shutdown` completes; then every feed is closed and
/// the call returns once the open connections have finished.
pub async fn serve(
    listener: tokio::net::TcpListener,
    hub: Arc<Hub>,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let closing = hub.clone();
    axum::serve(listener, router(hub))
        .with_graceful_shutdown(async move {
            shutdown.await;
            closing.close();
        })
        .await
}

/// Serves [`router`] on `listener` (bound, e.g. by [`std::net::TcpListener::bind`]) on a
/// runtime of its own (two worker threads), until `stop()` returns true (asked every 50 ms);
/// then as [`serve`].
pub fn serve_until(
    listener: std::net::TcpListener,
    hub: Arc<Hub>,
    stop: impl Fn() -> bool + Send + 'static,
) -> std::io::Result<()> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    runtime.block_on(async move {
        listener.set_nonblocking(true)?;
        let listener = tokio::net::TcpListener::from_std(listener)?;
        let shutdown = async move {
            let mut tick = tokio::time::interval(std::time::Duration::from_millis(50));
            while !stop() {
                tick.tick().await;
            }
        };
        serve(listener, hub, shutdown).await
    })
}
