//! The byte links under MAVLink, behind one trait (as rust-mavlink's `MavConnection`):
//! a UDP socket per vehicle for flight, an in-memory pipe for tests that drive the
//! protocol without ports, sleeps or a wall clock.
//!
//! A transport moves whole datagrams (over TCP: whole MAVLink frames, `tcp.rs`) and
//! never blocks: `recv` hands over one waiting datagram or `None`, `send` queues one
//! or says that there is nobody to send to. A transport with several peers (`udpin`
//! answering many senders, `tcpin` with many clients) names the peer of the last
//! datagram, so that [`share`] can give several vehicles one link and answer each at
//! the address its system id last spoke from.
use std::collections::VecDeque;
use std::net::{SocketAddr, UdpSocket};
use std::sync::{Arc, Mutex};

use super::spec::Endpoint;

/// Who sent a datagram, on a transport with several peers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Peer {
    Addr(SocketAddr),
    /// A client or pipe by index.
    Index(usize),
}

/// One datagram link (non-blocking).
pub trait Transport: Send {
    /// One waiting datagram into `buf`, its length; `None` when nothing waits.
    fn recv(&mut self, buf: &mut [u8]) -> Option<usize>;
    /// Send one datagram; `false` when there is nobody to send to yet (`udpin` before
    /// the first packet) or the link refused it.
    fn send(&mut self, bytes: &[u8]) -> bool;
    /// The peer of the last datagram received; `None` on a link with one fixed peer.
    fn last_peer(&self) -> Option<Peer> {
        None
    }
    /// Send to one peer seen before (a link with one fixed peer sends to it).
    fn send_to(&mut self, bytes: &[u8], _peer: Peer) -> bool {
        self.send(bytes)
    }
}

/// The ground station's transport for an endpoint.
pub fn open(ep: Endpoint) -> std::io::Result<Box<dyn Transport>> {
    Ok(match ep {
        Endpoint::In(_) | Endpoint::Out(_) => Box::new(UdpTransport::open(ep)?),
        Endpoint::TcpIn(a) => Box::new(super::tcp::TcpIn::bind(a)?),
        Endpoint::TcpOut(a) => Box::new(super::tcp::TcpOut::connect(a)?),
    })
}

/// A UDP socket (`udpin`: bound, answers whoever spoke last; `udpout`: an ephemeral
/// port of our own that sends to a fixed address).
pub struct UdpTransport {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    fixed: bool,
    last_from: Option<SocketAddr>,
}

impl UdpTransport {
    pub fn open(ep: Endpoint) -> std::io::Result<Self> {
        let (socket, peer, fixed) = match ep {
            Endpoint::In(a) => (UdpSocket::bind(a)?, None, false),
            Endpoint::Out(a) => {
                // Loopback peers from loopback (as before); others from any interface.
                let ip: std::net::IpAddr = match (a.is_ipv4(), a.ip().is_loopback()) {
                    (true, true) => std::net::Ipv4Addr::LOCALHOST.into(),
                    (true, false) => std::net::Ipv4Addr::UNSPECIFIED.into(),
                    (false, true) => std::net::Ipv6Addr::LOCALHOST.into(),
                    (false, false) => std::net::Ipv6Addr::UNSPECIFIED.into(),
                };
                (UdpSocket::bind((ip, 0))?, Some(a), true)
            }
            Endpoint::TcpIn(_) | Endpoint::TcpOut(_) => {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "a TCP endpoint is not a UDP socket",
                ))
            }
        };
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            peer,
            fixed,
            last_from: None,
        })
    }

    /// The bound address (`udpin:127.0.0.1:0` binds a port the OS picks).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }
}

impl Transport for UdpTransport {
    fn recv(&mut self, buf: &mut [u8]) -> Option<usize> {
        match self.socket.recv_from(buf) {
            Ok((n, from)) => {
                if !self.fixed {
                    self.peer = Some(from);
                }
                self.last_from = Some(from);
                Some(n)
            }
            Err(_) => None,
        }
    }

    fn send(&mut self, bytes: &[u8]) -> bool {
        self.peer
            .is_some_and(|p| self.socket.send_to(bytes, p).is_ok())
    }

    fn last_peer(&self) -> Option<Peer> {
        if self.fixed {
            None
        } else {
            self.last_from.map(Peer::Addr)
        }
    }

    fn send_to(&mut self, bytes: &[u8], peer: Peer) -> bool {
        match (self.fixed, peer) {
            (false, Peer::Addr(a)) => self.socket.send_to(bytes, a).is_ok(),
            _ => self.send(bytes),
        }
    }
}

type Queue = Arc<Mutex<VecDeque<Vec<u8>>>>;

/// One end of an in-memory datagram pipe ([`mem_pair`]). Nothing is lost or
/// reordered; a datagram longer than the receiver's buffer is cut, as UDP cuts it.
pub struct MemTransport {
    rx: Queue,
    tx: Queue,
}

/// Two connected ends: what one sends, the other receives, in order.
pub fn mem_pair() -> (MemTransport, MemTransport) {
    let (a, b): (Queue, Queue) = Default::default();
    (
        MemTransport {
            rx: a.clone(),
            tx: b.clone(),
        },
        MemTransport { rx: b, tx: a },
    )
}

impl MemTransport {
    /// Datagrams sent to this end and not yet received.
    pub fn waiting(&self) -> usize {
        self.rx.lock().map(|q| q.len()).unwrap_or(0)
    }
}

impl Transport for MemTransport {
    fn recv(&mut self, buf: &mut [u8]) -> Option<usize> {
        let d = self.rx.lock().ok()?.pop_front()?;
        let n = d.len().min(buf.len());
        buf[..n].copy_from_slice(&d[..n]);
        Some(n)
    }

    fn send(&mut self, bytes: &[u8]) -> bool {
        self.tx
            .lock()
            .map(|mut q| q.push_back(bytes.to_vec()))
            .is_ok()
    }
}

/// A hub of in-memory pipes: one ground-station end, `n` vehicle ends (one telemetry
/// radio that several vehicles share, in tests). The hub names each vehicle end as
/// `Peer::Index(j)`; a plain `send` goes to the vehicle that spoke last.
pub struct MemHub {
    pipes: Vec<(Queue, Queue)>,
    next: usize,
    last: Option<usize>,
}

/// The hub and its `n` vehicle ends.
pub fn mem_hub(n: usize) -> (MemHub, Vec<MemTransport>) {
    let mut pipes = Vec::new();
    let mut ends = Vec::new();
    for _ in 0..n {
        let (up, down): (Queue, Queue) = Default::default();
        ends.push(MemTransport {
            rx: down.clone(),
            tx: up.clone(),
        });
        pipes.push((up, down));
    }
    (
        MemHub {
            pipes,
            next: 0,
            last: None,
        },
        ends,
    )
}

impl Transport for MemHub {
    fn recv(&mut self, buf: &mut [u8]) -> Option<usize> {
        let n = self.pipes.len();
        for k in 0..n {
            let j = (self.next + k) % n;
            let d = self.pipes[j].0.lock().ok()?.pop_front();
            if let Some(d) = d {
                self.next = (j + 1) % n;
                self.last = Some(j);
                let m = d.len().min(buf.len());
                buf[..m].copy_from_slice(&d[..m]);
                return Some(m);
            }
        }
        None
    }

    fn send(&mut self, bytes: &[u8]) -> bool {
        self.last
            .is_some_and(|j| self.send_to(bytes, Peer::Index(j)))
    }

    fn last_peer(&self) -> Option<Peer> {
        self.last.map(Peer::Index)
    }

    fn send_to(&mut self, bytes: &[u8], peer: Peer) -> bool {
        let Peer::Index(j) = peer else { return false };
        self.pipes
            .get(j)
            .is_some_and(|p| p.1.lock().map(|mut q| q.push_back(bytes.to_vec())).is_ok())
    }
}

/// The system id of a MAVLink frame (v1 or v2), from its header.
pub fn frame_system_id(frame: &[u8]) -> Option<u8> {
    match frame.first()? {
        0xFD => frame.get(5).copied(),
        0xFE => frame.get(3).copied(),
        _ => None,
    }
}

struct Hub {
    link: Box<dyn Transport>,
    system_ids: Vec<u8>,
    queues: Vec<VecDeque<Vec<u8>>>,
    peers: Vec<Option<Peer>>,
    /// The link has named a peer at least once: it answers by address.
    addressed: bool,
    buf: Vec<u8>,
}

impl Hub {
    /// Sort every waiting datagram into its system id's queue. One from a system id
    /// that no vehicle here has (or that is no frame at all) goes to the first
    /// vehicle's queue, where the session counts it (`unknown_system`, `malformed`)
    /// and refuses it.
    fn pump(&mut self) {
        while let Some(n) = self.link.recv(&mut self.buf) {
            let d = self.buf[..n].to_vec();
            let peer = self.link.last_peer();
            self.addressed |= peer.is_some();
            let j = frame_system_id(&d).and_then(|s| self.system_ids.iter().position(|&x| x == s));
            match j {
                Some(j) => {
                    if peer.is_some() {
                        self.peers[j] = peer;
                    }
                    self.queues[j].push_back(d);
                }
                None => self.queues[0].push_back(d),
            }
        }
    }
}

/// One vehicle's view of a shared link.
struct Port {
    hub: Arc<Mutex<Hub>>,
    i: usize,
}

impl Transport for Port {
    fn recv(&mut self, buf: &mut [u8]) -> Option<usize> {
        let mut h = self.hub.lock().ok()?;
        h.pump();
        let d = h.queues[self.i].pop_front()?;
        let n = d.len().min(buf.len());
        buf[..n].copy_from_slice(&d[..n]);
        Some(n)
    }

    /// To the address this vehicle's system id last spoke from; on a link with one
    /// fixed peer (`udpout`, `tcpout`), to it. Before the vehicle has spoken on an
    /// addressed link, nothing (as `udpin` before its first packet).
    fn send(&mut self, bytes: &[u8]) -> bool {
        let Ok(mut h) = self.hub.lock() else {
            return false;
        };
        match (h.peers[self.i], h.addressed) {
            (Some(p), _) => h.link.send_to(bytes, p),
            (None, false) => h.link.send(bytes),
            (None, true) => false,
        }
    }
}

/// One link for the vehicles with these system ids (in `[[live.vehicles]]` order):
/// their datagrams told apart by system id, each answered where it last spoke from.
/// One id: the link itself (the session refuses a stranger's packets on it).
pub fn share(link: Box<dyn Transport>, system_ids: &[u8]) -> Vec<Box<dyn Transport>> {
    let n = system_ids.len();
    if n == 1 {
        return vec![link];
    }
    let hub = Arc::new(Mutex::new(Hub {
        link,
        system_ids: system_ids.to_vec(),
        queues: vec![VecDeque::new(); n],
        peers: vec![None; n],
        addressed: false,
        buf: vec![0u8; 2048],
    }));
    (0..n)
        .map(|i| {
            Box::new(Port {
                hub: hub.clone(),
                i,
            }) as Box<dyn Transport>
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pipe_delivers_in_order_and_cuts_long_datagrams() {
        let (mut a, mut b) = mem_pair();
        assert!(a.send(b"one"));
        assert!(a.send(b"second"));
        assert_eq!(b.waiting(), 2);
        let mut buf = [0u8; 4];
        assert_eq!(b.recv(&mut buf), Some(3));
        assert_eq!(&buf[..3], b"one");
        assert_eq!(b.recv(&mut buf), Some(4));
        assert_eq!(&buf, b"seco");
        assert_eq!(b.recv(&mut buf), None);
        assert!(b.send(b"back"));
        assert_eq!(a.recv(&mut buf), Some(4));
        assert_eq!(a.recv(&mut buf), None);
    }

    /// Poll `t` until a datagram is there; 10 s is a failure bound, not a pause.
    fn recv_within(t: &mut UdpTransport, buf: &mut [u8]) -> Option<usize> {
        let t0 = std::time::Instant::now();
        while t0.elapsed() < std::time::Duration::from_secs(10) {
            if let Some(n) = t.recv(buf) {
                return Some(n);
            }
            std::thread::yield_now();
        }
        None
    }

    #[test]
    fn udp_in_answers_whoever_spoke_last() {
        let mut gcs = UdpTransport::open(Endpoint::In(([127, 0, 0, 1], 0).into())).unwrap();
        let addr = gcs.local_addr().unwrap();
        assert!(
            !gcs.send(b"nobody yet"),
            "udpin has no peer before a packet"
        );
        let mut uav = UdpTransport::open(Endpoint::Out(addr)).unwrap();
        assert!(uav.send(b"hello"));
        let mut buf = [0u8; 16];
        assert_eq!(recv_within(&mut gcs, &mut buf), Some(5));
        assert!(gcs.send(b"reply"));
        assert_eq!(recv_within(&mut uav, &mut buf), Some(5));
        assert_eq!(&buf[..5], b"reply");
    }

    fn frame(sys: u8) -> Vec<u8> {
        use mavlink::dialects::ardupilotmega::*;
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        crate::live::encode(sys, 1, 0, &hb, None)
    }

    #[test]
    fn a_shared_link_sorts_by_system_id_and_answers_each_where_it_spoke() {
        let (hub, mut ends) = mem_hub(3);
        // Three radios behind one hub; vehicles 7 and 9 are ours, 5 is not.
        let mut ports = share(Box::new(hub), &[7, 9]);
        assert!(!ports[0].send(b"x"), "nobody has spoken yet");
        ends[1].send(&frame(9));
        ends[0].send(&frame(7));
        ends[2].send(&frame(5));
        let mut buf = [0u8; 300];
        let n = ports[1].recv(&mut buf).expect("9's frame on 9's port");
        assert_eq!(frame_system_id(&buf[..n]), Some(9));
        assert_eq!(ports[1].recv(&mut buf), None);
        // 7's port has 7's frame, then the stranger's (the session refuses it).
        let n = ports[0].recv(&mut buf).unwrap();
        assert_eq!(frame_system_id(&buf[..n]), Some(7));
        let n = ports[0].recv(&mut buf).unwrap();
        assert_eq!(frame_system_id(&buf[..n]), Some(5));
        // Replies go to where each system id spoke from.
        assert!(ports[0].send(b"to 7"));
        assert!(ports[1].send(b"to 9"));
        assert_eq!(ends[0].recv(&mut buf), Some(4));
        assert_eq!(&buf[..4], b"to 7");
        assert_eq!(ends[1].recv(&mut buf), Some(4));
        assert_eq!(&buf[..4], b"to 9");
        assert_eq!(ends[2].recv(&mut buf), None, "the stranger hears nothing");
    }

    #[test]
    fn a_shared_fixed_link_sends_before_anyone_spoke() {
        let (a, mut b) = mem_pair();
        let mut ports = share(Box::new(a), &[1, 2]);
        assert!(ports[1].send(b"hello"));
        let mut buf = [0u8; 8];
        assert_eq!(b.recv(&mut buf), Some(5));
    }
}
