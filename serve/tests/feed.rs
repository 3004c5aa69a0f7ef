//! The server under load on loopback: clients coming and going, a slow client, late joiners.
//! Each test is bounded (fixed rounds, a timeout on every wait) and stops its server.

use spikelane_serve::{Event, Hub};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::{AsyncBufReadExt, AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::oneshot;

const WAIT: Duration = Duration::from_secs(30);

/// A server on a free port; dropping the sender shuts it down.
async fn start(hub: Arc<Hub>) -> (String, oneshot::Sender<()>, tokio::task::JoinHandle<()>) {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let (tx, rx) = oneshot::channel::<()>();
    let server = tokio::spawn(async move {
        spikelane_serve::serve(listener, hub, async move {
            let _ = rx.await;
        })
        .await
        .unwrap();
    });
    (addr, tx, server)
}

/// A feed read over HTTP/1.0 (no chunked encoding: the body is the event stream itself).
struct Sse {
    reader: BufReader<TcpStream>,
}

impl Sse {
    async fn open(addr: &str) -> Sse {
        let mut stream = TcpStream::connect(addr).await.unwrap();
        stream
            .write_all(b"GET /events HTTP/1.0\r\nHost: test\r\n\r\n")
            .await
            .unwrap();
        let mut reader = BufReader::new(stream);
        let mut head = String::new();
        loop {
            let mut line = String::new();
            reader.read_line(&mut line).await.unwrap();
            if line == "\r\n" || line.is_empty() {
                break;
            }
            head.push_str(&line.to_ascii_lowercase());
        }
        assert!(
            head.starts_with("http/1.0 200") || head.starts_with("http/1.1 200"),
            "{head}"
        );
        assert!(head.contains("content-type: text/event-stream"), "{head}");
        Sse { reader }
    }

    /// The next event: its type (`None`: default) and data; `None` when the stream ends.
    async fn next(&mut self) -> Option<(Option<String>, String)> {
        let (mut kind, mut data) = (None, None::<String>);
        loop {
            let mut line = String::new();
            if self.reader.read_line(&mut line).await.unwrap() == 0 {
                return None;
            }
            let line = line.trim_end_matches(['\r', '\n']);
            if line.is_empty() {
                if let Some(data) = data.take() {
                    return Some((kind, data));
                }
                continue;
            }
            if let Some(k) = line.strip_prefix("event: ") {
                kind = Some(k.to_string());
            } else if let Some(d) = line.strip_prefix("data: ") {
                data = Some(d.to_string());
            }
        }
    }
}

async fn eventually(what: &str, mut ok: impl FnMut() -> bool) {
    let started = Instant::now();
    while !ok() {
        assert!(started.elapsed() < WAIT, "timed out waiting for {what}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// 100 clients at a time connect, read an event (or leave at once), and go, 5 rounds, while
/// events are published every millisecond; afterwards none is counted as connected and the
/// server still serves the page and the feed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clients_come_and_go() {
    let hub = Arc::new(Hub::new(256));
    let (addr, stop, server) = start(hub.clone()).await;
    let publisher = {
        let hub = hub.clone();
        tokio::spawn(async move {
            for i in 0u64.. {
                hub.publish(Event::message(format!("{{\"i\":{i}}}")));
                tokio::time::sleep(Duration::from_millis(1)).await;
            }
        })
    };
    for round in 0..5 {
        let clients: Vec<_> = (0..100)
            .map(|c| {
                let addr = addr.clone();
                tokio::spawn(async move {
                    if c % 2 == 0 {
                        // Connects and goes without reading a byte.
                        let mut s = TcpStream::connect(&addr).await.unwrap();
                        s.write_all(b"GET /events HTTP/1.0\r\n\r\n").await.unwrap();
                    } else {
                        let mut sse = Sse::open(&addr).await;
                        let (kind, data) = sse.next().await.unwrap();
                        assert_eq!(kind, None);
                        assert!(data.starts_with("{\"i\":"), "{data}");
                    }
                })
            })
            .collect();
        for c in clients {
            tokio::time::timeout(WAIT, c)
                .await
                .expect("client finished")
                .unwrap();
        }
        eventually(&format!("round {round}'s clients to be gone"), || {
            hub.stats().clients == 0
        })
        .await;
    }
    // Every reading client was served; a client gone before its request was read never was.
    let connections = hub.stats().connections;
    assert!((250..=500).contains(&connections), "{connections}");
    let mut page = TcpStream::connect(&addr).await.unwrap();
    page.write_all(b"GET / HTTP/1.0\r\n\r\n").await.unwrap();
    let mut body = String::new();
    page.read_to_string(&mut body).await.unwrap();
    assert!(body.starts_with("HTTP/1.0 200") && body.contains("<canvas id=\"road\""));
    let mut sse = Sse::open(&addr).await;
    assert!(sse.next().await.is_some());
    publisher.abort();
    drop(stop);
    tokio::time::timeout(WAIT, server)
        .await
        .expect("server stopped")
        .unwrap();
    // Closing ended the open feed.
    assert!(sse.next().await.is_none());
}

/// A client that stops reading loses events (counted, and told so when it reads again) while
/// a client that reads gets every event in order, published at the same pace as without it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_client_does_not_slow_the_stream() {
    const N: usize = 20_000;
    // A ring of 1,024 events at 8 events per ms: the reading client may be descheduled for
    // about 100 ms (a loaded machine) without losing one; the stalled one falls behind anyway.
    let hub = Arc::new(Hub::new(1024));
    let (addr, stop, server) = start(hub.clone()).await;
    let mut slow = Sse::open(&addr).await;
    let mut fast = Sse::open(&addr).await;
    eventually("both clients", || hub.stats().clients == 2).await;
    let payload = "x".repeat(2000);
    let reading = tokio::spawn(async move {
        let mut got = Vec::with_capacity(N);
        while got.len() < N {
            let (kind, data) = fast.next().await.unwrap();
            assert_eq!(kind, None, "the fast client lost events");
            got.push(data);
        }
        got
    });
    let started = Instant::now();
    for i in 0..N {
        hub.publish(Event::message(format!("{i} {payload}")));
        if i % 8 == 7 {
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
    }
    let publishing = started.elapsed();
    let got = tokio::time::timeout(WAIT, reading).await.unwrap().unwrap();
    for (i, data) in got.iter().enumerate() {
        assert!(
            data.starts_with(&format!("{i} ")),
            "event {i}: {}",
            &data[..20]
        );
    }
    // 40 MB went by; the slow client's socket buffers hold a small part, its ring 1,024 events.
    let mut first_dropped = None;
    while let Some((kind, data)) = slow.next().await {
        if kind.as_deref() == Some("dropped") {
            first_dropped = Some(data);
            break;
        }
    }
    let dropped = first_dropped.expect("the slow client is told it lost events");
    let n: u64 = dropped
        .trim_start_matches("{\"dropped\":")
        .trim_end_matches('}')
        .parse()
        .unwrap();
    assert!(
        n > 0 && hub.stats().dropped >= n,
        "{dropped} {:?}",
        hub.stats()
    );
    // Pacing alone is 2,500 sleeps of at least 1 ms; a publisher held up by the stalled client
    // would wait for it forever (it never reads), so a bound of a few times the pacing tells.
    assert!(
        publishing < Duration::from_secs(20),
        "publishing took {publishing:?}"
    );
    eprintln!(
        "published {N} events of 2 KB in {publishing:?}; the slow client lost {} events",
        hub.stats().dropped
    );
    drop(stop);
    tokio::time::timeout(WAIT, server)
        .await
        .expect("server stopped")
        .unwrap();
}

/// A client that connects late gets the latest event of each sticky type first, then the
/// feed; named types keep their name.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn late_clients_get_the_sticky_events_first() {
    let hub = Arc::new(Hub::new(16));
    let (addr, stop, server) = start(hub.clone()).await;
    hub.publish_sticky(Event::named("road", "{\"v\":1}"));
    hub.publish_sticky(Event::named("stats", "{\"n\":1}"));
    hub.publish_sticky(Event::named("stats", "{\"n\":2}"));
    hub.publish(Event::message("lost: nobody listened"));
    let mut sse = Sse::open(&addr).await;
    assert_eq!(
        sse.next().await,
        Some((Some("road".into()), "{\"v\":1}".into()))
    );
    assert_eq!(
        sse.next().await,
        Some((Some("stats".into()), "{\"n\":2}".into()))
    );
    eventually("the client", || hub.stats().clients == 1).await;
    hub.publish(Event::message("{\"u\":1}"));
    assert_eq!(sse.next().await, Some((None, "{\"u\":1}".into())));
    drop(stop);
    tokio::time::timeout(WAIT, server)
        .await
        .expect("server stopped")
        .unwrap();
}
