//! MAVLink links over UDP and TCP, with a receive loop that counts bad packets and never dies.
//!
//! A [`Link`] is opened from an address string as ground stations and autopilots write them:
//!
//! | address | meaning |
//! |---|---|
//! | `udpin:HOST:PORT` | bind there; talk to every peer heard from in the last [`UDP_PEER_TIMEOUT`] |
//! | `udpout:HOST:PORT` | send to there from an ephemeral port; accept replies from anyone |
//! | `tcpin:HOST:PORT` | listen; any number of clients, each may come and go |
//! | `tcpout:HOST:PORT` | connect, and reconnect whenever the connection drops |
//!
//! `udp:` is read as `udpin:` and `tcp:` as `tcpout:` (MAVProxy's and pymavlink's meaning).
//! Port 0 binds a free port; [`Link::local_addr`] tells which.
//!
//! The MAVLink framing and the ardupilotmega dialect (MAVLink 1 and 2 received, MAVLink 2 sent,
//! extensions on) come from the `mavlink` crate; the sockets are our own, because a simulated
//! vehicle serves several ground stations at once and must survive their reconnects (the crate's
//! `tcpin` accepts a single client once, and its `udpin` answers only the last sender).
//!
//! Every decoded message is delivered on an `mpsc` channel as an [`Incoming`]. A frame that fails
//! to decode (unknown message id, an enum value out of range) or a datagram with no valid frame
//! in it is counted in [`LinkCounts::bad`] and skipped; CRC-invalid bytes inside a TCP stream are
//! skipped by the framer. The receive tasks end only when the link is dropped.
//!
//! A frame of a known message that the dialect refuses (an enum value it does not know, such as
//! COMMAND_LONG command 12345) is not lost: it arrives as an [`Unparsed`] [`frame::RawMessage`]
//! on the channel of [`Link::take_unparsed`], so a vehicle can still answer it and a router can
//! still forward it ([`Link::send_raw`]).
//!
//! **Signing** ([`LinkOptions::signing`], MAVLink 2 message signing, see [`signing`]): every
//! frame sent is signed with the link's id ([`LinkOptions::link_id`]); unsigned frames (except
//! RADIO_STATUS), frames with a wrong signature, replays and stale streams are dropped and
//! counted ([`LinkCounts::unsigned`], [`LinkCounts::bad_signature`], [`LinkCounts::replayed`]).
//! Without a key nothing is checked and nothing is signed.

pub mod frame;
pub mod signing;

use std::collections::HashMap;
use std::io;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, ToSocketAddrs};
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use mavlink::{MAVLinkMessageRaw, MavHeader, MavlinkVersion, Message as _};
use tokio::io::AsyncWriteExt;
use tokio::net::{TcpListener, TcpStream, UdpSocket};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;
use tokio::time::Instant;

/// The dialect spoken on every link: ardupilotmega (which includes common).
pub use mavlink::dialects::ardupilotmega as dialect;
/// A message of the ardupilotmega dialect.
pub type Message = dialect::MavMessage;

/// A UDP peer not heard from for this long is no longer sent to (`udpin` links).
pub const UDP_PEER_TIMEOUT: Duration = Duration::from_secs(10);
/// Capacity of the incoming-message channel; messages beyond it are counted as dropped.
pub const INCOMING_CAPACITY: usize = 4096;
/// Pause between reconnect attempts of a `tcpout` link.
pub const TCP_RECONNECT_PAUSE: Duration = Duration::from_millis(250);

/// Errors opening a link.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// The address string could not be understood.
    #[error(
        "bad link address {input:?}: {message} (expected udpin:|udpout:|tcpin:|tcpout:HOST:PORT)"
    )]
    Address {
        /// The text given.
        input: String,
        /// What is wrong.
        message: String,
    },
    /// Binding or connecting failed.
    #[error("cannot open {address}: {source}")]
    Io {
        /// The address being opened.
        address: String,
        /// The operating system's error.
        #[source]
        source: io::Error,
    },
}

/// Where and how a link talks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Address {
    /// Bind and serve every UDP peer that writes to us.
    UdpIn(SocketAddr),
    /// Send to a UDP peer.
    UdpOut(SocketAddr),
    /// Listen for TCP clients.
    TcpIn(SocketAddr),
    /// Connect (and keep reconnecting) to a TCP server.
    TcpOut(SocketAddr),
}

impl Address {
    /// The socket address in the string.
    pub fn socket_addr(&self) -> SocketAddr {
        match *self {
            Address::UdpIn(a) | Address::UdpOut(a) | Address::TcpIn(a) | Address::TcpOut(a) => a,
        }
    }

    /// The scheme: `udpin`, `udpout`, `tcpin` or `tcpout`.
    pub fn scheme(&self) -> &'static str {
        match self {
            Address::UdpIn(_) => "udpin",
            Address::UdpOut(_) => "udpout",
            Address::TcpIn(_) => "tcpin",
            Address::TcpOut(_) => "tcpout",
        }
    }
}

impl std::fmt::Display for Address {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.scheme(), self.socket_addr())
    }
}

impl FromStr for Address {
    type Err = LinkError;

    fn from_str(s: &str) -> Result<Self, LinkError> {
        let bad = |message: &str| LinkError::Address {
            input: s.to_string(),
            message: message.to_string(),
        };
        let (scheme, rest) = s.split_once(':').ok_or_else(|| bad("no scheme"))?;
        let addr = rest
            .to_socket_addrs()
            .map_err(|e| bad(&format!("{rest:?}: {e}")))?
            .next()
            .ok_or_else(|| bad("host resolves to no address"))?;
        match scheme {
            "udpin" | "udp" => Ok(Address::UdpIn(addr)),
            "udpout" => Ok(Address::UdpOut(addr)),
            "tcpin" => Ok(Address::TcpIn(addr)),
            "tcpout" | "tcp" => Ok(Address::TcpOut(addr)),
            other => Err(bad(&format!("unknown scheme {other:?}"))),
        }
    }
}

/// How a link signs and checks frames.
#[derive(Debug, Clone, Default)]
pub struct LinkOptions {
    /// Sign every frame sent and accept only correctly signed frames (RADIO_STATUS excepted).
    pub signing: Option<signing::SigningKey>,
    /// The link id written into signed frames (one per link of a program: 0, 1, ...).
    pub link_id: u8,
}

/// A frame of a known message whose payload the dialect refuses (see the module doc).
#[derive(Debug, Clone)]
pub struct Unparsed {
    /// The socket address of the sender.
    pub peer: SocketAddr,
    /// The MAVLink header.
    pub header: MavHeader,
    /// The message id and payload.
    pub raw: frame::RawMessage,
}

/// Capacity of the unparsed-frame channel; frames beyond it (or before anyone took it) are
/// counted as bad.
pub const UNPARSED_CAPACITY: usize = 256;

/// One decoded message and who sent it.
#[derive(Debug, Clone)]
pub struct Incoming {
    /// The socket address of the sender.
    pub peer: SocketAddr,
    /// The MAVLink header (system and component id, sequence).
    pub header: MavHeader,
    /// The MAVLink version of the frame.
    pub version: MavlinkVersion,
    /// The message.
    pub message: Message,
}

/// A snapshot of a link's counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkCounts {
    /// Messages decoded and delivered.
    pub received: u64,
    /// Frames or datagrams that could not be decoded (counted and skipped).
    pub bad: u64,
    /// Messages decoded but dropped because the consumer lagged behind.
    pub dropped: u64,
    /// Messages sent (once per peer).
    pub sent: u64,
    /// Send failures (once per peer).
    pub send_errors: u64,
    /// Frames dropped on a signed link because they were not signed.
    pub unsigned: u64,
    /// Frames dropped on a signed link because their signature was wrong.
    pub bad_signature: u64,
    /// Frames dropped on a signed link as replays (or stale new streams).
    pub replayed: u64,
    /// Frames kept raw because the dialect refused a value in them.
    pub unparsed: u64,
}

#[derive(Debug, Default)]
struct Stats {
    received: AtomicU64,
    bad: AtomicU64,
    dropped: AtomicU64,
    sent: AtomicU64,
    send_errors: AtomicU64,
    unsigned: AtomicU64,
    bad_signature: AtomicU64,
    replayed: AtomicU64,
    unparsed: AtomicU64,
}

impl Stats {
    fn bump(counter: &AtomicU64) {
        counter.fetch_add(1, Ordering::Relaxed);
    }
}

type TcpClients = Arc<Mutex<HashMap<u64, (SocketAddr, mpsc::Sender<Arc<[u8]>>)>>>;

#[derive(Debug)]
enum Outbound {
    Udp {
        socket: Arc<UdpSocket>,
        /// Peers and when they were last heard from.
        peers: Arc<Mutex<HashMap<SocketAddr, Instant>>>,
        /// The fixed destination of a `udpout` link.
        fixed: Option<SocketAddr>,
    },
    Tcp {
        clients: TcpClients,
    },
}

#[derive(Debug)]
struct Inner {
    address: Address,
    local: SocketAddr,
    stats: Arc<Stats>,
    sequence: AtomicU8,
    outbound: Outbound,
    tasks: Mutex<Vec<JoinHandle<()>>>,
    signer: Option<Mutex<signing::Signer>>,
    unparsed: Mutex<Option<mpsc::Receiver<Unparsed>>>,
}

/// What a receive task needs: where to deliver, what to count, how to check signatures.
#[derive(Debug, Clone)]
struct Rx {
    tx: mpsc::Sender<Incoming>,
    unparsed: mpsc::Sender<Unparsed>,
    stats: Arc<Stats>,
    verifier: Option<Arc<Mutex<signing::Verifier>>>,
}

impl Drop for Inner {
    fn drop(&mut self) {
        if let Ok(tasks) = self.tasks.get_mut() {
            for t in tasks.drain(..) {
                t.abort();
            }
        }
    }
}

/// An open MAVLink link; cheap to clone. Its tasks stop when the last clone is dropped.
#[derive(Debug, Clone)]
pub struct Link {
    inner: Arc<Inner>,
}

impl Link {
    /// Opens a link from an address string such as `udpin:127.0.0.1:0` and returns it with the
    /// channel on which every decoded incoming message arrives. Must run inside a tokio runtime.
    pub async fn open(address: &str) -> Result<(Link, mpsc::Receiver<Incoming>), LinkError> {
        let parsed: Address = address.parse()?;
        Self::open_address(parsed).await
    }

    /// Opens a link to a parsed [`Address`].
    pub async fn open_address(
        address: Address,
    ) -> Result<(Link, mpsc::Receiver<Incoming>), LinkError> {
        Self::open_with(address, LinkOptions::default()).await
    }

    /// Opens a link to `address` with signing options.
    pub async fn open_with(
        address: Address,
        options: LinkOptions,
    ) -> Result<(Link, mpsc::Receiver<Incoming>), LinkError> {
        let io_err = |source| LinkError::Io {
            address: address.to_string(),
            source,
        };
        let (tx, rx) = mpsc::channel(INCOMING_CAPACITY);
        let (unparsed_tx, unparsed_rx) = mpsc::channel(UNPARSED_CAPACITY);
        let stats = Arc::new(Stats::default());
        let tx = Rx {
            tx,
            unparsed: unparsed_tx,
            stats: stats.clone(),
            verifier: options
                .signing
                .clone()
                .map(|k| Arc::new(Mutex::new(signing::Verifier::new(k)))),
        };
        let mut tasks = Vec::new();
        let (local, outbound) = match address {
            Address::UdpIn(addr) | Address::UdpOut(addr) => {
                let bind = match address {
                    Address::UdpIn(_) => addr,
                    _ => SocketAddr::new(unspecified_like(addr.ip()), 0),
                };
                let socket = Arc::new(UdpSocket::bind(bind).await.map_err(io_err)?);
                let local = socket.local_addr().map_err(io_err)?;
                let peers = Arc::new(Mutex::new(HashMap::new()));
                let fixed = matches!(address, Address::UdpOut(_)).then_some(addr);
                tasks.push(tokio::spawn(udp_receive_loop(
                    socket.clone(),
                    peers.clone(),
                    fixed.is_none(),
                    tx,
                )));
                (
                    local,
                    Outbound::Udp {
                        socket,
                        peers,
                        fixed,
                    },
                )
            }
            Address::TcpIn(addr) => {
                let listener = TcpListener::bind(addr).await.map_err(io_err)?;
                let local = listener.local_addr().map_err(io_err)?;
                let clients: TcpClients = Arc::new(Mutex::new(HashMap::new()));
                tasks.push(tokio::spawn(tcp_accept_loop(listener, clients.clone(), tx)));
                (local, Outbound::Tcp { clients })
            }
            Address::TcpOut(addr) => {
                let clients: TcpClients = Arc::new(Mutex::new(HashMap::new()));
                tasks.push(tokio::spawn(tcp_connect_loop(addr, clients.clone(), tx)));
                (addr, Outbound::Tcp { clients })
            }
        };
        let inner = Inner {
            address,
            local,
            stats,
            sequence: AtomicU8::new(0),
            outbound,
            tasks: Mutex::new(tasks),
            signer: options
                .signing
                .map(|k| Mutex::new(signing::Signer::new(k, options.link_id))),
            unparsed: Mutex::new(Some(unparsed_rx)),
        };
        Ok((
            Link {
                inner: Arc::new(inner),
            },
            rx,
        ))
    }

    /// The address this link was opened with.
    pub fn address(&self) -> Address {
        self.inner.address
    }

    /// The bound local address (`udpin`, `udpout`, `tcpin`), or the server's address (`tcpout`).
    pub fn local_addr(&self) -> SocketAddr {
        self.inner.local
    }

    /// The counters so far.
    pub fn counts(&self) -> LinkCounts {
        let s = &self.inner.stats;
        LinkCounts {
            received: s.received.load(Ordering::Relaxed),
            bad: s.bad.load(Ordering::Relaxed),
            dropped: s.dropped.load(Ordering::Relaxed),
            sent: s.sent.load(Ordering::Relaxed),
            send_errors: s.send_errors.load(Ordering::Relaxed),
            unsigned: s.unsigned.load(Ordering::Relaxed),
            bad_signature: s.bad_signature.load(Ordering::Relaxed),
            replayed: s.replayed.load(Ordering::Relaxed),
            unparsed: s.unparsed.load(Ordering::Relaxed),
        }
    }

    /// Whether frames are signed and checked on this link.
    pub fn is_signed(&self) -> bool {
        self.inner.signer.is_some()
    }

    /// The channel of frames the dialect could not decode ([`Unparsed`]); `Some` only on the
    /// first call. Until it is taken (and when its reader lags) such frames are counted as bad.
    pub fn take_unparsed(&self) -> Option<mpsc::Receiver<Unparsed>> {
        self.inner.unparsed.lock().ok()?.take()
    }

    /// How many peers a message sent now would reach.
    pub fn peer_count(&self) -> usize {
        match &self.inner.outbound {
            Outbound::Udp { peers, fixed, .. } => {
                if fixed.is_some() {
                    1
                } else {
                    live_udp_peers(peers).len()
                }
            }
            Outbound::Tcp { clients } => clients.lock().map(|c| c.len()).unwrap_or(0),
        }
    }

    /// Sends `message` as MAVLink 2 from `system_id`/`component_id` to every peer; the link
    /// numbers the sequence. Returns the number of peers it was handed to (0 when nobody is
    /// connected yet). Send failures are counted, never returned: a link outlives its peers.
    pub async fn send(&self, system_id: u8, component_id: u8, message: &Message) -> usize {
        let mut payload = [0u8; 255];
        let n = message.ser(MavlinkVersion::V2, &mut payload);
        let bytes = self.frame(system_id, component_id, message.message_id(), &payload[..n]);
        self.send_bytes(&bytes).await
    }

    /// Sends a raw message (one the dialect cannot represent, e.g. a COMMAND_ACK for an
    /// unknown command id) as [`Self::send`] does.
    pub async fn send_raw(
        &self,
        system_id: u8,
        component_id: u8,
        raw: &frame::RawMessage,
    ) -> usize {
        let bytes = self.frame(system_id, component_id, raw.msgid, &raw.payload);
        self.send_bytes(&bytes).await
    }

    /// The next frame of this link: numbered, and signed when the link signs.
    fn frame(&self, system_id: u8, component_id: u8, msgid: u32, payload: &[u8]) -> Vec<u8> {
        let header = MavHeader {
            system_id: u32::from(system_id),
            component_id,
            sequence: self.inner.sequence.fetch_add(1, Ordering::Relaxed),
        };
        match &self.inner.signer {
            Some(m) => match m.lock() {
                Ok(mut s) => frame::encode(
                    header,
                    msgid,
                    payload,
                    Some((&mut s, signing::timestamp_now())),
                ),
                Err(_) => frame::encode(header, msgid, payload, None),
            },
            None => frame::encode(header, msgid, payload, None),
        }
    }

    /// Sends raw bytes (already framed, or deliberately not: tests inject garbage this way) to
    /// every peer. Returns the number of peers reached.
    pub async fn send_bytes(&self, bytes: &[u8]) -> usize {
        let stats = &self.inner.stats;
        match &self.inner.outbound {
            Outbound::Udp {
                socket,
                peers,
                fixed,
            } => {
                let targets = match fixed {
                    Some(f) => vec![*f],
                    None => live_udp_peers(peers),
                };
                let mut n = 0;
                for t in targets {
                    match socket.send_to(bytes, t).await {
                        Ok(_) => {
                            n += 1;
                            Stats::bump(&stats.sent);
                        }
                        Err(_) => Stats::bump(&stats.send_errors),
                    }
                }
                n
            }
            Outbound::Tcp { clients } => {
                let shared: Arc<[u8]> = Arc::from(bytes);
                let senders: Vec<_> = match clients.lock() {
                    Ok(c) => c.values().map(|(_, s)| s.clone()).collect(),
                    Err(_) => Vec::new(),
                };
                let mut n = 0;
                for s in senders {
                    match s.try_send(shared.clone()) {
                        Ok(()) => {
                            n += 1;
                            Stats::bump(&stats.sent);
                        }
                        Err(_) => Stats::bump(&stats.send_errors),
                    }
                }
                n
            }
        }
    }
}

fn unspecified_like(ip: IpAddr) -> IpAddr {
    match ip {
        IpAddr::V4(v4) if v4.is_loopback() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        IpAddr::V4(_) => IpAddr::V4(Ipv4Addr::UNSPECIFIED),
        IpAddr::V6(v6) if v6.is_loopback() => IpAddr::V6(std::net::Ipv6Addr::LOCALHOST),
        IpAddr::V6(_) => IpAddr::V6(std::net::Ipv6Addr::UNSPECIFIED),
    }
}

fn live_udp_peers(peers: &Mutex<HashMap<SocketAddr, Instant>>) -> Vec<SocketAddr> {
    let now = Instant::now();
    match peers.lock() {
        Ok(mut p) => {
            p.retain(|_, seen| now.duration_since(*seen) < UDP_PEER_TIMEOUT);
            p.keys().copied().collect()
        }
        Err(_) => Vec::new(),
    }
}

/// Decodes every frame in `bytes`, delivering messages and counting failures. Returns the
/// number of frames accepted (delivered or kept raw).
fn decode_datagram(bytes: &[u8], peer: SocketAddr, rx: &Rx) -> usize {
    let mut reader = mavlink::MavlinkReader::new(bytes);
    let (mut good, mut frames) = (0usize, 0usize);
    loop {
        match reader.read_any_raw_message::<Message>() {
            Ok(raw) => {
                frames += 1;
                good += usize::from(accept(rx, peer, &raw));
            }
            Err(mavlink::error::MessageReadError::Parse(_)) => {
                frames += 1;
                Stats::bump(&rx.stats.bad);
            }
            Err(mavlink::error::MessageReadError::Io(_)) => break,
        }
    }
    if frames == 0 && !bytes.is_empty() {
        Stats::bump(&rx.stats.bad); // a datagram with no valid frame at all
    }
    good
}

/// Checks and delivers one CRC-valid frame; true when it was accepted.
fn accept(rx: &Rx, peer: SocketAddr, raw: &MAVLinkMessageRaw) -> bool {
    let decoded = match &rx.verifier {
        Some(v) => match v.lock() {
            Ok(mut v) => frame::decode(raw, Some(&mut v), signing::timestamp_now()),
            Err(_) => frame::Decoded::Bad,
        },
        None => frame::decode(raw, None, 0),
    };
    let stats = &rx.stats;
    match decoded {
        frame::Decoded::Message(header, version, message) => {
            Stats::bump(&stats.received);
            if rx
                .tx
                .try_send(Incoming {
                    peer,
                    header,
                    version,
                    message,
                })
                .is_err()
            {
                Stats::bump(&stats.dropped);
            }
            true
        }
        frame::Decoded::Unparsed(header, raw) => {
            Stats::bump(&stats.unparsed);
            if rx
                .unparsed
                .try_send(Unparsed { peer, header, raw })
                .is_err()
            {
                Stats::bump(&stats.bad);
            }
            true
        }
        frame::Decoded::Rejected(r) => {
            Stats::bump(match r {
                signing::Rejection::Unsigned => &stats.unsigned,
                signing::Rejection::BadSignature => &stats.bad_signature,
                signing::Rejection::Replay | signing::Rejection::Stale => &stats.replayed,
            });
            false
        }
        frame::Decoded::Bad => {
            Stats::bump(&stats.bad);
            false
        }
    }
}

async fn udp_receive_loop(
    socket: Arc<UdpSocket>,
    peers: Arc<Mutex<HashMap<SocketAddr, Instant>>>,
    learn_peers: bool,
    rx: Rx,
) {
    let mut buf = vec![0u8; 65_536];
    loop {
        match socket.recv_from(&mut buf).await {
            Ok((n, peer)) => {
                let good = decode_datagram(&buf[..n], peer, &rx);
                if learn_peers && good > 0 {
                    if let Ok(mut p) = peers.lock() {
                        p.insert(peer, Instant::now());
                    }
                }
            }
            // e.g. ICMP port unreachable reported on the next receive: the peer is not up yet.
            Err(_) => tokio::time::sleep(Duration::from_millis(5)).await,
        }
    }
}

async fn tcp_accept_loop(listener: TcpListener, clients: TcpClients, rx: Rx) {
    let mut next_id = 0u64;
    let mut sessions: Vec<AbortGuard> = Vec::new();
    loop {
        match listener.accept().await {
            Ok((stream, peer)) => {
                sessions.retain(|s| !s.0.is_finished());
                next_id += 1;
                sessions.push(AbortGuard(tokio::spawn(tcp_session(
                    stream,
                    peer,
                    next_id,
                    clients.clone(),
                    rx.clone(),
                ))));
            }
            Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    }
}

/// Aborts the task when dropped, so a session never outlives the loop that started it.
struct AbortGuard(JoinHandle<()>);

impl Drop for AbortGuard {
    fn drop(&mut self) {
        self.0.abort();
    }
}

async fn tcp_connect_loop(addr: SocketAddr, clients: TcpClients, rx: Rx) {
    let mut id = 0u64;
    loop {
        if let Ok(Ok(stream)) =
            tokio::time::timeout(Duration::from_secs(2), TcpStream::connect(addr)).await
        {
            id += 1;
            tcp_session(stream, addr, id, clients.clone(), rx.clone()).await;
        }
        tokio::time::sleep(TCP_RECONNECT_PAUSE).await;
    }
}

/// Serves one TCP connection until it closes: registers a writer, decodes incoming frames.
async fn tcp_session(stream: TcpStream, peer: SocketAddr, id: u64, clients: TcpClients, rx: Rx) {
    let _ = stream.set_nodelay(true);
    let (read_half, mut write_half) = stream.into_split();
    let (out_tx, mut out_rx) = mpsc::channel::<Arc<[u8]>>(1024);
    if let Ok(mut c) = clients.lock() {
        c.insert(id, (peer, out_tx));
    }
    let writer = AbortGuard(tokio::spawn(async move {
        while let Some(bytes) = out_rx.recv().await {
            if write_half.write_all(&bytes).await.is_err() {
                break;
            }
        }
    }));
    let mut reader = mavlink::AsyncMavlinkReader::new(read_half);
    loop {
        match reader.read_any_raw_message::<Message>().await {
            Ok(raw) => {
                accept(&rx, peer, &raw);
            }
            Err(mavlink::error::MessageReadError::Parse(_)) => Stats::bump(&rx.stats.bad),
            Err(mavlink::error::MessageReadError::Io(_)) => break,
        }
        if writer.0.is_finished() {
            break;
        }
    }
    if let Ok(mut c) = clients.lock() {
        c.remove(&id);
    }
    drop(writer);
}

#[cfg(test)]
mod tests {
    use super::*;
    use dialect::{MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA};
    use rand::{Rng, SeedableRng};

    fn heartbeat() -> Message {
        Message::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 4,
            mavtype: MavType::MAV_TYPE_SURFACE_BOAT,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        })
    }

    #[test]
    fn addresses_parse() {
        let a: Address = "udpin:127.0.0.1:14550".parse().unwrap();
        assert_eq!(a, Address::UdpIn("127.0.0.1:14550".parse().unwrap()));
        assert_eq!(a.to_string(), "udpin:127.0.0.1:14550");
        assert!(matches!(
            "tcp:127.0.0.1:5760".parse(),
            Ok(Address::TcpOut(_))
        ));
        assert!(matches!(
            "udp:127.0.0.1:5760".parse(),
            Ok(Address::UdpIn(_))
        ));
        for bad in [
            "",
            "127.0.0.1:1",
            "serial:/dev/ttyS0:57600",
            "udpin:nohostport",
            "udpin:1.2.3.4:99999",
        ] {
            let e = bad.parse::<Address>().unwrap_err();
            assert!(e.to_string().contains("bad link address"), "{bad}: {e}");
        }
    }

    async fn recv(rx: &mut mpsc::Receiver<Incoming>) -> Incoming {
        tokio::time::timeout(Duration::from_secs(5), rx.recv())
            .await
            .expect("timed out")
            .expect("channel closed")
    }

    #[tokio::test]
    async fn udp_in_and_out_talk_both_ways() {
        let (server, mut srx) = Link::open("udpin:127.0.0.1:0").await.unwrap();
        let port = server.local_addr().port();
        assert_ne!(port, 0);
        let (client, mut crx) = Link::open(&format!("udpout:127.0.0.1:{port}"))
            .await
            .unwrap();
        assert_eq!(server.send(1, 1, &heartbeat()).await, 0, "no peer yet");
        assert_eq!(client.send(255, 190, &heartbeat()).await, 1);
        let got = recv(&mut srx).await;
        assert_eq!(got.header.system_id, 255);
        assert!(matches!(got.message, Message::HEARTBEAT(_)));
        assert_eq!(server.peer_count(), 1);
        assert_eq!(server.send(1, 1, &heartbeat()).await, 1);
        let back = recv(&mut crx).await;
        assert_eq!((back.header.system_id, back.header.component_id), (1, 1));
    }

    #[tokio::test]
    async fn tcp_serves_several_clients_and_reconnects() {
        let (server, mut srx) = Link::open("tcpin:127.0.0.1:0").await.unwrap();
        let addr = format!("tcpout:{}", server.local_addr());
        let (c1, mut r1) = Link::open(&addr).await.unwrap();
        let (c2, mut r2) = Link::open(&addr).await.unwrap();
        // wait until both are connected
        for _ in 0..200 {
            if server.peer_count() == 2 && c1.peer_count() == 1 && c2.peer_count() == 1 {
                break;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        assert_eq!(server.peer_count(), 2);
        assert_eq!(server.send(1, 1, &heartbeat()).await, 2);
        recv(&mut r1).await;
        recv(&mut r2).await;
        c1.send(200, 1, &heartbeat()).await;
        assert_eq!(recv(&mut srx).await.header.system_id, 200);
        drop(c1);
        for _ in 0..200 {
            if server.peer_count() == 1 {
                break;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        assert_eq!(server.peer_count(), 1);
    }

    /// Random bytes, truncated frames and frames with unknown ids: the receive loop counts
    /// them, keeps going, and still delivers the good messages sent after them.
    #[tokio::test]
    async fn random_bytes_never_kill_the_receive_loop() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for scheme in ["udpin", "tcpin"] {
            let (server, mut srx) = Link::open(&format!("{scheme}:127.0.0.1:0")).await.unwrap();
            let out = if scheme == "udpin" {
                "udpout"
            } else {
                "tcpout"
            };
            let (client, _crx) = Link::open(&format!("{out}:{}", server.local_addr()))
                .await
                .unwrap();
            while client.peer_count() == 0 {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
            let mut good_frame = Vec::new();
            mavlink::write_versioned_msg(
                &mut good_frame,
                MavlinkVersion::V2,
                MavHeader::default(),
                &heartbeat(),
            )
            .unwrap();
            for i in 0..300 {
                let len = rng.gen_range(1..300);
                let mut junk: Vec<u8> = (0..len).map(|_| rng.gen()).collect();
                if i % 3 == 0 {
                    // a plausible v2 start marker with garbage after it
                    junk[0] = 0xFD;
                }
                if i % 5 == 0 {
                    // a truncated good frame
                    junk = good_frame[..rng.gen_range(1..good_frame.len())].to_vec();
                }
                client.send_bytes(&junk).await;
            }
            // After the garbage: good messages must still arrive.
            let mut seen = 0;
            for _ in 0..50 {
                client.send(42, 1, &heartbeat()).await;
                if let Ok(Some(m)) =
                    tokio::time::timeout(Duration::from_millis(100), srx.recv()).await
                {
                    if m.header.system_id == 42 {
                        seen += 1;
                        if seen >= 3 {
                            break;
                        }
                    }
                }
            }
            assert!(seen >= 3, "{scheme}: good messages after garbage: {seen}");
            if scheme == "udpin" {
                assert!(server.counts().bad >= 100, "{:?}", server.counts());
            }
        }
    }
}
