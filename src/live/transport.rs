//! The byte links under MAVLink, behind one trait (as rust-mavlink's `MavConnection`):
//! a UDP socket per vehicle for flight, an in-memory pipe for tests that drive the
//! protocol without ports, sleeps or a wall clock.
//!
//! A transport moves whole datagrams and never blocks: `recv` hands over one waiting
//! datagram or `None`, `send` queues one or says that there is nobody to send to.
use std::collections::VecDeque;
use std::net::{SocketAddr, UdpSocket};
use std::sync::{Arc, Mutex};

use super::spec::Endpoint;

/// One datagram link to a peer (non-blocking).
pub trait Transport: Send {
    /// One waiting datagram into `buf`, its length; `None` when nothing waits.
    fn recv(&mut self, buf: &mut [u8]) -> Option<usize>;
    /// Send one datagram; `false` when there is nobody to send to yet (`udpin` before
    /// the first packet) or the link refused it.
    fn send(&mut self, bytes: &[u8]) -> bool;
}

/// A UDP socket (`udpin`: bound, answers whoever spoke last; `udpout`: an ephemeral
/// port of our own that sends to a fixed address).
pub struct UdpTransport {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    fixed: bool,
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
        };
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            peer,
            fixed,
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
                Some(n)
            }
            Err(_) => None,
        }
    }

    fn send(&mut self, bytes: &[u8]) -> bool {
        self.peer
            .is_some_and(|p| self.socket.send_to(bytes, p).is_ok())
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
        assert!(!gcs.send(b"nobody yet"), "udpin has no peer before a packet");
        let mut uav = UdpTransport::open(Endpoint::Out(addr)).unwrap();
        assert!(uav.send(b"hello"));
        let mut buf = [0u8; 16];
        assert_eq!(recv_within(&mut gcs, &mut buf), Some(5));
        assert!(gcs.send(b"reply"));
        assert_eq!(recv_within(&mut uav, &mut buf), Some(5));
        assert_eq!(&buf[..5], b"reply");
    }
}
