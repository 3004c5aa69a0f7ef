//! A real `nats-server` on a free loopback port, for tests and benchmarks; stopped (killed and
//! reaped) when dropped.
//!
//! The binary is `$SPIKELANE_NATS_SERVER` if set, else `nats-server` on `PATH` or in
//! `/usr/sbin` (where Debian's package puts it). When there is none, [`NatsServer::start`]
//! fails with a message saying how to install it: a test that needs the server fails, it never
//! passes without one.

use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The environment variable naming the server binary.
pub const SERVER_ENV: &str = "SPIKELANE_NATS_SERVER";

/// How long a starting server may take to accept connections.
const READY_WITHIN: Duration = Duration::from_secs(10);

/// Why no server runs.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    #[error(
        "nats-server not found ({looked}): install it (`apt-get update && apt-get install -y \
         nats-server` on Debian or Ubuntu, binary /usr/sbin/nats-server) or set {SERVER_ENV} to \
         its path"
    )]
    Missing { looked: String },
    #[error("cannot start {binary}: {message}")]
    Start { binary: String, message: String },
}

/// A running server (see the module docs).
pub struct NatsServer {
    child: Child,
    port: u16,
}

impl NatsServer {
    /// The server binary (see the module docs).
    pub fn binary() -> Result<PathBuf, ServerError> {
        if let Some(path) = std::env::var_os(SERVER_ENV) {
            let path = PathBuf::from(path);
            if path.is_file() {
                return Ok(path);
            }
            return Err(ServerError::Missing {
                looked: format!("{SERVER_ENV}={} is not a file", path.display()),
            });
        }
        let path = std::env::var_os("PATH").unwrap_or_default();
        std::env::split_paths(&path)
            .chain([PathBuf::from("/usr/sbin"), PathBuf::from("/usr/local/sbin")])
            .map(|dir| dir.join("nats-server"))
            .find(|p| p.is_file())
            .ok_or_else(|| ServerError::Missing {
                looked: "not on PATH, nor in /usr/sbin or /usr/local/sbin".into(),
            })
    }

    /// Starts a server on 127.0.0.1 at a free port and waits until it accepts connections.
    pub fn start() -> Result<NatsServer, ServerError> {
        let binary = Self::binary()?;
        let shown = binary.display().to_string();
        let fail = |message: String| ServerError::Start {
            binary: shown.clone(),
            message,
        };
        // A port the system just gave out is free unless another process takes it at once;
        // then the server exits and the next try takes another.
        let mut last = String::new();
        for _ in 0..3 {
            let port = TcpListener::bind((Ipv4Addr::LOCALHOST, 0))
                .and_then(|l| l.local_addr())
                .map_err(|e| fail(format!("no free port: {e}")))?
                .port();
            let mut child = Command::new(&binary)
                .args(["-a", "127.0.0.1", "-p", &port.to_string()])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| fail(e.to_string()))?;
            let addr = SocketAddr::from((Ipv4Addr::LOCALHOST, port));
            let started = Instant::now();
            while started.elapsed() < READY_WITHIN {
                if let Ok(Some(status)) = child.try_wait() {
                    last = format!("exited with {status} (port {port})");
                    break;
                }
                if TcpStream::connect_timeout(&addr, Duration::from_millis(100)).is_ok() {
                    return Ok(NatsServer { child, port });
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = child.kill();
            let _ = child.wait();
            if last.is_empty() {
                last = format!("not accepting connections on port {port} after {READY_WITHIN:?}");
            }
        }
        Err(fail(last))
    }

    /// The server's process id (to read its CPU time, say).
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// `nats://127.0.0.1:PORT`.
    pub fn url(&self) -> String {
        format!("nats://127.0.0.1:{}", self.port)
    }
}

impl Drop for NatsServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
