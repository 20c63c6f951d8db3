//! MAVLink over TCP (`tcpin:ADDR:PORT`, `tcpout:ADDR:PORT`): a byte stream cut into
//! frames, so that the session sees one frame per datagram as over UDP.
//!
//! [`Framer`] finds each frame by its magic byte and length (v1 `0xFE`: 8 bytes around
//! the payload; v2 `0xFD`: 12, plus 13 of signature when the header says so) and keeps
//! it only when its CRC holds; otherwise it drops one byte and looks again, so a
//! stream that starts mid-frame or carries noise resynchronises.
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::time::{Duration, Instant};

use mavlink::MAVLinkMessageRaw;

use super::link::{check, Verdict};
use super::transport::{Peer, Transport};

/// Bytes kept waiting for a frame's end before they are taken for noise.
const MAX_BUFFERED: usize = 1 << 16;
/// Wait between two reconnection attempts of `tcpout`, s.
const RECONNECT_S: f64 = 1.0;

/// A byte stream into MAVLink frames.
#[derive(Default)]
pub struct Framer {
    buf: Vec<u8>,
}

impl Framer {
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
        if self.buf.len() > MAX_BUFFERED {
            let cut = self.buf.len() - MAX_BUFFERED;
            self.buf.drain(..cut);
        }
    }

    /// The next whole CRC-valid frame, if the stream holds one. A magic byte whose
    /// frame is not complete yet does not hold back a valid frame behind it: noise
    /// that looks like the start of a long frame would otherwise delay the stream
    /// until that many bytes had come.
    pub fn next_frame(&mut self) -> Option<Vec<u8>> {
        // The first magic whose frame may still complete: what is before it is noise.
        let mut keep_from = None;
        let mut p = 0;
        while p < self.buf.len() {
            let Some(off) = self.buf[p..].iter().position(|&b| b == 0xFD || b == 0xFE) else {
                break;
            };
            p += off;
            match frame_len(&self.buf[p..]) {
                Some(total) if p + total <= self.buf.len() => {
                    if is_one_frame(&self.buf[p..p + total]) {
                        self.buf.drain(..p);
                        return Some(self.buf.drain(..total).collect());
                    }
                }
                _ => {
                    keep_from.get_or_insert(p);
                }
            }
            p += 1;
        }
        let cut = keep_from.unwrap_or(self.buf.len());
        self.buf.drain(..cut);
        None
    }
}

/// The length of the frame that starts `b` (at a magic byte), once its header says.
fn frame_len(b: &[u8]) -> Option<usize> {
    let len = *b.get(1)? as usize;
    Some(if b[0] == 0xFD {
        let signed = b.get(2)? & 0x01 != 0;
        12 + len + if signed { 13 } else { 0 }
    } else {
        8 + len
    })
}

/// Whether `bytes` are exactly one CRC-valid frame (the link's `check` also finds a
/// frame further in, which is not what a framer may take).
fn is_one_frame(bytes: &[u8]) -> bool {
    match check(bytes, None) {
        (Verdict::Ok, Some(MAVLinkMessageRaw::V1(r))) => r.raw_bytes() == bytes,
        (Verdict::Ok, Some(MAVLinkMessageRaw::V2(r))) => r.raw_bytes() == bytes,
        _ => false,
    }
}

/// One TCP stream, non-blocking, with its framer.
struct Stream {
    s: TcpStream,
    framer: Framer,
    open: bool,
}

impl Stream {
    fn new(s: TcpStream) -> std::io::Result<Self> {
        s.set_nonblocking(true)?;
        s.set_nodelay(true)?;
        Ok(Self {
            s,
            framer: Framer::default(),
            open: true,
        })
    }

    /// Read what the stream has, then the next frame.
    fn next(&mut self) -> Option<Vec<u8>> {
        let mut chunk = [0u8; 4096];
        while self.open {
            match self.s.read(&mut chunk) {
                Ok(0) => self.open = false,
                Ok(n) => self.framer.push(&chunk[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => self.open = false,
            }
        }
        self.framer.next_frame()
    }

    /// Write a whole frame (a frame cut short would desynchronise the peer).
    fn write(&mut self, bytes: &[u8]) -> bool {
        if !self.open {
            return false;
        }
        let mut done = 0;
        let t0 = Instant::now();
        while done < bytes.len() {
            match self.s.write(&bytes[done..]) {
                Ok(0) => break,
                Ok(n) => done += n,
                // A full socket buffer: wait briefly rather than cut the frame.
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    if t0.elapsed() > Duration::from_millis(200) {
                        break;
                    }
                    std::thread::yield_now();
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => {
                    self.open = false;
                    break;
                }
            }
        }
        done == bytes.len()
    }
}

/// `tcpout`: a client of a vehicle's (or SITL's, or a router's) TCP server. A dropped
/// connection is re-tried at most once a second.
pub struct TcpOut {
    addr: SocketAddr,
    stream: Option<Stream>,
    last_try: Instant,
}

impl TcpOut {
    pub fn connect(addr: SocketAddr) -> std::io::Result<Self> {
        let s = TcpStream::connect_timeout(&addr, Duration::from_secs(5))?;
        Ok(Self {
            addr,
            stream: Some(Stream::new(s)?),
            last_try: Instant::now(),
        })
    }

    fn stream(&mut self) -> Option<&mut Stream> {
        if self.stream.as_ref().is_some_and(|s| !s.open)
            && self.last_try.elapsed().as_secs_f64() >= RECONNECT_S
        {
            self.last_try = Instant::now();
            self.stream = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200))
                .ok()
                .and_then(|s| Stream::new(s).ok())
                .or(self.stream.take());
        }
        self.stream.as_mut()
    }
}

fn deliver(frame: Vec<u8>, buf: &mut [u8]) -> usize {
    let n = frame.len().min(buf.len());
    buf[..n].copy_from_slice(&frame[..n]);
    n
}

impl Transport for TcpOut {
    fn recv(&mut self, buf: &mut [u8]) -> Option<usize> {
        let f = self.stream()?.next()?;
        Some(deliver(f, buf))
    }

    fn send(&mut self, bytes: &[u8]) -> bool {
        self.stream().is_some_and(|s| s.write(bytes))
    }
}

/// `tcpin`: a server; every client that connects is a peer (a router, or one
/// vehicle each), answered by [`Peer::Index`].
pub struct TcpIn {
    listener: TcpListener,
    clients: Vec<Stream>,
    next: usize,
    last: Option<usize>,
}

impl TcpIn {
    pub fn bind(addr: SocketAddr) -> std::io::Result<Self> {
        let listener = TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        Ok(Self {
            listener,
            clients: Vec::new(),
            next: 0,
            last: None,
        })
    }

    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.listener.local_addr().ok()
    }

    fn accept(&mut self) {
        while let Ok((s, _)) = self.listener.accept() {
            if let Ok(s) = Stream::new(s) {
                self.clients.push(s);
            }
        }
    }
}

impl Transport for TcpIn {
    fn recv(&mut self, buf: &mut [u8]) -> Option<usize> {
        self.accept();
        let n = self.clients.len();
        for k in 0..n {
            let j = (self.next + k) % n;
            if let Some(f) = self.clients[j].next() {
                self.next = (j + 1) % n;
                self.last = Some(j);
                return Some(deliver(f, buf));
            }
        }
        None
    }

    /// To the client heard last.
    fn send(&mut self, bytes: &[u8]) -> bool {
        self.last_peer().is_some_and(|p| self.send_to(bytes, p))
    }

    fn last_peer(&self) -> Option<Peer> {
        self.last.map(Peer::Index)
    }

    fn send_to(&mut self, bytes: &[u8], peer: Peer) -> bool {
        match peer {
            Peer::Index(j) => self.clients.get_mut(j).is_some_and(|c| c.write(bytes)),
            Peer::Addr(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::*;

    fn frame(sys: u8, seq: u8) -> Vec<u8> {
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        crate::live::encode(sys, 1, seq, &hb, None)
    }

    #[test]
    fn frames_split_anywhere_and_noise_between_them() {
        let mut stream = b"\xfd\x09garbage".to_vec(); // a false start, then noise
        stream.extend(frame(1, 0));
        stream.extend(b"\xfe\xfe\x00");
        stream.extend(frame(2, 1));
        let mut f = Framer::default();
        let mut got = Vec::new();
        // One byte at a time: a frame is whole before it is handed over.
        for b in &stream {
            f.push(std::slice::from_ref(b));
            while let Some(fr) = f.next_frame() {
                got.push(fr);
            }
        }
        assert_eq!(got, vec![frame(1, 0), frame(2, 1)]);
    }

    /// Poll `t` until it yields a frame; 10 s is a failure bound, not a pause.
    fn recv_within(t: &mut dyn Transport, buf: &mut [u8]) -> Option<usize> {
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            if let Some(n) = t.recv(buf) {
                return Some(n);
            }
            std::thread::yield_now();
        }
        None
    }

    #[test]
    fn tcp_in_and_out_carry_frames_both_ways() {
        let mut server = TcpIn::bind(([127, 0, 0, 1], 0).into()).unwrap();
        let addr = server.local_addr().unwrap();
        let mut client = TcpOut::connect(addr).unwrap();
        assert!(client.send(&frame(3, 0)));
        let mut buf = [0u8; 300];
        let n = recv_within(&mut server, &mut buf).expect("a frame at the server");
        assert_eq!(&buf[..n], &frame(3, 0)[..]);
        assert_eq!(server.last_peer(), Some(Peer::Index(0)));
        assert!(server.send(&frame(255, 7)));
        let n = recv_within(&mut client, &mut buf).expect("the reply");
        assert_eq!(&buf[..n], &frame(255, 7)[..]);
    }
}
