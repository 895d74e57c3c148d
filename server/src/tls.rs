//! TLS in the server itself (rustls): the certificate chain and key from the config's `tls.cert`
//! and `tls.key` (PEM), reloaded without a restart on SIGHUP or when either file changes, so a
//! renewed certificate takes effect for the next connection while open ones go on. Handshakes
//! run off the accept loop, each with a deadline, so a client that never finishes one holds
//! nothing but its own task.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, SystemTime};

use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer};
use rustls::server::{ClientHello, ResolvesServerCert};
use rustls::sign::CertifiedKey;
use serde::{Deserialize, Serialize};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Semaphore, mpsc, watch};
use tokio_rustls::TlsAcceptor;
use tokio_rustls::server::TlsStream;

/// The server's certificate (PEM chain, leaf first) and private key (PEM, PKCS#8, PKCS#1 or
/// SEC1), reloaded on SIGHUP or when a file changes.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tls {
    pub cert: PathBuf,
    pub key: PathBuf,
    /// Seconds between checks of the files' modification times.
    #[serde(default = "default_tls_check")]
    pub check_s: f64,
}

fn default_tls_check() -> f64 {
    5.0
}

/// A handshake not done within this time is dropped.
const HANDSHAKE: Duration = Duration::from_secs(10);
/// Handshakes in progress at most; further connections wait in the kernel's backlog.
const HANDSHAKES: usize = 1024;

/// The certificate served now, swapped whole on reload.
pub struct Certificates {
    tls: Tls,
    current: RwLock<Arc<CertifiedKey>>,
    /// Modification times of the files last loaded.
    loaded: Mutex<(Option<SystemTime>, Option<SystemTime>)>,
}

impl std::fmt::Debug for Certificates {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Certificates({} / {})",
            self.tls.cert.display(),
            self.tls.key.display()
        )
    }
}

fn modified(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

/// The chain and key of `tls`, checked: at least one certificate, a key rustls can sign with.
fn read(tls: &Tls) -> anyhow::Result<CertifiedKey> {
    let certs: Vec<CertificateDer<'static>> = CertificateDer::pem_file_iter(&tls.cert)
        .map_err(|e| anyhow::anyhow!("tls.cert {}: {e}", tls.cert.display()))?
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("tls.cert {}: {e}", tls.cert.display()))?;
    anyhow::ensure!(
        !certs.is_empty(),
        "tls.cert {}: no PEM certificate in it",
        tls.cert.display()
    );
    let key =
        PrivateKeyDer::from_pem_file(&tls.key).map_err(|e| anyhow::anyhow!("tls.key {}: {e}", tls.key.display()))?;
    let signing = rustls::crypto::ring::sign::any_supported_type(&key)
        .map_err(|e| anyhow::anyhow!("tls.key {}: {e}", tls.key.display()))?;
    let certified = CertifiedKey::new(certs, signing);
    certified.keys_match().map_err(|e| {
        anyhow::anyhow!(
            "tls.key {} does not match tls.cert {}: {e}",
            tls.key.display(),
            tls.cert.display()
        )
    })?;
    Ok(certified)
}

impl Certificates {
    pub fn load(tls: &Tls) -> anyhow::Result<Arc<Certificates>> {
        let stamps = (modified(&tls.cert), modified(&tls.key));
        Ok(Arc::new(Certificates {
            current: RwLock::new(Arc::new(read(tls)?)),
            loaded: Mutex::new(stamps),
            tls: tls.clone(),
        }))
    }

    /// Reads the files again; on any problem the certificate served stays the old one.
    pub fn reload(&self) -> anyhow::Result<()> {
        let stamps = (modified(&self.tls.cert), modified(&self.tls.key));
        let fresh = read(&self.tls)?;
        *self.current.write().expect("certificate lock") = Arc::new(fresh);
        *self.loaded.lock().expect("stamps lock") = stamps;
        Ok(())
    }

    fn changed(&self) -> bool {
        let stamps = (modified(&self.tls.cert), modified(&self.tls.key));
        *self.loaded.lock().expect("stamps lock") != stamps
    }

    /// The rustls configuration serving these certificates (HTTP/1.1: the websocket needs it).
    pub fn server_config(self: &Arc<Self>) -> anyhow::Result<Arc<rustls::ServerConfig>> {
        // ring (no aws-lc build); it lacks the post-quantum key exchange that deprecates it.
        #[allow(deprecated)]
        let provider = Arc::new(rustls::crypto::ring::default_provider());
        let mut config = rustls::ServerConfig::builder_with_provider(provider)
            .with_safe_default_protocol_versions()?
            .with_no_client_auth()
            .with_cert_resolver(self.clone());
        config.alpn_protocols = vec![b"http/1.1".to_vec()];
        Ok(Arc::new(config))
    }
}

impl ResolvesServerCert for Certificates {
    fn resolve(&self, _hello: ClientHello<'_>) -> Option<Arc<CertifiedKey>> {
        Some(self.current.read().expect("certificate lock").clone())
    }
}

/// Reloads on SIGHUP, and when the files' modification times change (checked every
/// `tls.check_s` seconds), until `stop`.
pub async fn watch_files(certs: Arc<Certificates>, mut stop: watch::Receiver<bool>) {
    let every = Duration::from_secs_f64(certs.tls.check_s.max(0.1));
    #[cfg(unix)]
    let mut hangup = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::hangup()).ok();
    loop {
        #[cfg(unix)]
        let hup = async {
            match hangup.as_mut() {
                Some(s) => {
                    s.recv().await;
                }
                None => std::future::pending().await,
            }
        };
        #[cfg(not(unix))]
        let hup = std::future::pending::<()>();
        let why = tokio::select! {
            _ = stop.changed() => return,
            _ = hup => "SIGHUP",
            _ = tokio::time::sleep(every) => {
                if !certs.changed() { continue; }
                "the files changed"
            }
        };
        match certs.reload() {
            Ok(()) => tracing::info!("TLS certificate reloaded ({why})"),
            Err(e) => tracing::error!("TLS certificate not reloaded ({why}), the old one is served: {e:#}"),
        }
    }
}

/// Accepted TCP connections after their TLS handshake.
pub struct TlsListener {
    ready: mpsc::Receiver<(TlsStream<TcpStream>, SocketAddr)>,
    local: SocketAddr,
}

impl TlsListener {
    /// Takes over `tcp`: a task accepts and hands each connection to its own handshake task.
    pub fn new(tcp: TcpListener, config: Arc<rustls::ServerConfig>) -> std::io::Result<TlsListener> {
        let local = tcp.local_addr()?;
        let (tx, ready) = mpsc::channel(64);
        let acceptor = TlsAcceptor::from(config);
        let slots = Arc::new(Semaphore::new(HANDSHAKES));
        tokio::spawn(async move {
            loop {
                let Ok(slot) = slots.clone().acquire_owned().await else {
                    return;
                };
                let (stream, addr) = match tcp.accept().await {
                    Ok(accepted) => accepted,
                    Err(e) => {
                        tracing::warn!("accepting a connection: {e}");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                        continue;
                    }
                };
                if tx.is_closed() {
                    return;
                }
                let (acceptor, tx) = (acceptor.clone(), tx.clone());
                tokio::spawn(async move {
                    match tokio::time::timeout(HANDSHAKE, acceptor.accept(stream)).await {
                        Ok(Ok(tls)) => {
                            let _ = tx.send((tls, addr)).await;
                        }
                        Ok(Err(e)) => tracing::debug!(%addr, "TLS handshake failed: {e}"),
                        Err(_) => tracing::debug!(%addr, "TLS handshake timed out"),
                    }
                    drop(slot);
                });
            }
        });
        Ok(TlsListener { ready, local })
    }
}

impl axum::serve::Listener for TlsListener {
    type Io = TlsStream<TcpStream>;
    type Addr = SocketAddr;

    async fn accept(&mut self) -> (Self::Io, Self::Addr) {
        match self.ready.recv().await {
            Some(accepted) => accepted,
            // The accept task only ends with the runtime.
            None => std::future::pending().await,
        }
    }

    fn local_addr(&self) -> std::io::Result<Self::Addr> {
        Ok(self.local)
    }
}
