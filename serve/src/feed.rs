//! `GET /events`: one client's Server-Sent Events, the hub's sticky events first, then every
//! event published, until the hub closes or the client goes.

use crate::hub::{Event, Hub};
use axum::extract::State;
use axum::response::sse::{self, KeepAlive, Sse};
use futures_util::Stream;
use std::collections::VecDeque;
use std::convert::Infallible;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::{broadcast, watch};

/// The feed of one client (counted in [`Hub::stats`] while it lives).
struct Client {
    hub: Arc<Hub>,
    rx: broadcast::Receiver<Event>,
    first: VecDeque<Event>,
    closed: watch::Receiver<bool>,
}

impl Drop for Client {
    fn drop(&mut self) {
        self.hub.clients.fetch_sub(1, Ordering::Relaxed);
    }
}

pub(crate) async fn events(
    State(hub): State<Arc<Hub>>,
) -> Sse<impl Stream<Item = Result<sse::Event, Infallible>>> {
    let (rx, first, closed) = hub.subscribe();
    hub.clients.fetch_add(1, Ordering::Relaxed);
    hub.connections.fetch_add(1, Ordering::Relaxed);
    let client = Client {
        hub,
        rx,
        first: first.into(),
        closed,
    };
    let stream = futures_util::stream::unfold(client, |mut c| async move {
        let event = next(&mut c).await?;
        Some((Ok(event), c))
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

/// The client's next event; `None` when the hub closes.
async fn next(c: &mut Client) -> Option<sse::Event> {
    if *c.closed.borrow() {
        return None;
    }
    if let Some(e) = c.first.pop_front() {
        return Some(to_sse(&e));
    }
    tokio::select! {
        received = c.rx.recv() => match received {
            Ok(e) => Some(to_sse(&e)),
            Err(RecvError::Lagged(n)) => {
                c.hub.dropped.fetch_add(n, Ordering::Relaxed);
                Some(to_sse(&Event::named("dropped", format!("{{\"dropped\":{n}}}"))))
            }
            Err(RecvError::Closed) => None,
        },
        _ = c.closed.wait_for(|&closed| closed) => None,
    }
}

fn to_sse(e: &Event) -> sse::Event {
    let event = match e.kind {
        Some(kind) => sse::Event::default().event(kind),
        None => sse::Event::default(),
    };
    event.data(&*e.data)
}
