//! When a chunk arrived: the kernel's receive time of its bytes, not the reader's wake-up.
//!
//! A reader that has slept for a whole delay wakes tens to hundreds of µs after its bytes came
//! in (on this project's VMs, more the longer it slept). Stamping a chunk when `read` returns
//! adds that wake-up to the emulated delay. On Linux the socket is asked for the kernel's
//! receive timestamps (`SO_TIMESTAMPNS`) and each read takes the stamp of its last segment with
//! `recvmsg`; elsewhere, or if the kernel refuses, the chunk is stamped when the read returns.

use std::io;
use std::net::TcpStream;
use std::time::{Duration, Instant, SystemTime};

/// Reads from a socket, returning each chunk with when its bytes arrived.
pub(crate) struct StampedReader {
    kernel: bool,
}

impl StampedReader {
    /// Asks `socket` for kernel receive timestamps (falls back to read-time stamps).
    pub(crate) fn new(socket: &TcpStream) -> Self {
        Self { kernel: imp::enable(socket) }
    }

    /// Whether the stamps are the kernel's.
    pub(crate) fn kernel_stamps(&self) -> bool {
        self.kernel
    }

    /// Reads into `buf`: the bytes read (0 at the end of the stream) and when they arrived,
    /// never later than now.
    pub(crate) fn read(&self, socket: &TcpStream, buf: &mut [u8]) -> io::Result<(usize, Instant)> {
        if self.kernel {
            let (n, stamp) = imp::recv(socket, buf)?;
            // The wall clock first: a pause between the two reads (a preempted thread) then
            // makes the age short and the chunk late, never early. Read the other way round,
            // a 33 µs pause released a chunk 33 µs before its delay (a loaded suite run).
            let wall = SystemTime::now();
            let now = Instant::now();
            let arrived = stamp
                .and_then(|t| wall.duration_since(t).ok())
                .and_then(|age| now.checked_sub(age.min(MAX_AGE)))
                .unwrap_or(now);
            Ok((n, arrived))
        } else {
            let n = io::Read::read(&mut &*socket, buf)?;
            Ok((n, Instant::now()))
        }
    }
}

/// A stamp older than this is not believed (a wall-clock step between the kernel's stamp and
/// now): the chunk is then stamped at most this far back.
const MAX_AGE: Duration = Duration::from_secs(1);

#[cfg(target_os = "linux")]
mod imp {
    use std::io::{self, IoSliceMut};
    use std::net::TcpStream;
    use std::time::{Duration, SystemTime, UNIX_EPOCH};

    use nix::sys::socket::{
        ControlMessageOwned, MsgFlags, recvmsg, setsockopt, sockopt::ReceiveTimestampns,
    };

    pub(super) fn enable(socket: &TcpStream) -> bool {
        setsockopt(socket, ReceiveTimestampns, &true).is_ok()
    }

    pub(super) fn recv(
        socket: &TcpStream,
        buf: &mut [u8],
    ) -> io::Result<(usize, Option<SystemTime>)> {
        use std::os::fd::AsRawFd as _;
        let mut space = nix::cmsg_space!(nix::sys::time::TimeSpec);
        let mut iov = [IoSliceMut::new(buf)];
        let msg = loop {
            match recvmsg::<()>(socket.as_raw_fd(), &mut iov, Some(&mut space), MsgFlags::empty()) {
                Ok(msg) => break msg,
                Err(nix::errno::Errno::EINTR) => {}
                Err(e) => return Err(io::Error::from(e)),
            }
        };
        let mut stamp = None;
        for c in msg.cmsgs().map_err(io::Error::from)? {
            if let ControlMessageOwned::ScmTimestampns(t) = c {
                let (s, ns) = (u64::try_from(t.tv_sec()), u32::try_from(t.tv_nsec()));
                if let (Ok(s), Ok(ns)) = (s, ns) {
                    stamp = UNIX_EPOCH.checked_add(Duration::new(s, ns));
                }
            }
        }
        Ok((msg.bytes, stamp))
    }
}

#[cfg(not(target_os = "linux"))]
mod imp {
    use std::io;
    use std::net::TcpStream;
    use std::time::SystemTime;

    pub(super) fn enable(_socket: &TcpStream) -> bool {
        false
    }

    pub(super) fn recv(
        _socket: &TcpStream,
        _buf: &mut [u8],
    ) -> io::Result<(usize, Option<SystemTime>)> {
        Err(io::Error::new(io::ErrorKind::Unsupported, "kernel receive stamps are Linux's"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write as _;

    /// Bytes that waited in the socket are stamped when they arrived, not when they are read.
    /// (The kernel turns receive stamps on asynchronously after the first socket asks, so the
    /// first segments may come unstamped, and are then stamped when read: the test tries a few
    /// times.)
    #[test]
    fn a_chunk_is_stamped_when_it_arrived_not_when_it_was_read() {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let mut tx = TcpStream::connect(listener.local_addr().unwrap()).unwrap();
        let (rx, _) = listener.accept().unwrap();
        let reader = StampedReader::new(&rx);
        let mut buf = [0u8; 16];
        let mut waits = Vec::new();
        for _ in 0..20 {
            let sent = Instant::now();
            tx.write_all(b"hello").unwrap();
            // The bytes wait in the socket while the reader "sleeps".
            std::thread::sleep(Duration::from_millis(20));
            let (n, arrived) = reader.read(&rx, &mut buf).unwrap();
            let read_at = Instant::now();
            assert_eq!(&buf[..n], b"hello");
            assert!(arrived <= read_at);
            // Never before the bytes were sent (1 ms for the two clocks' reading).
            assert!(arrived + Duration::from_millis(1) >= sent, "stamped before it was sent");
            let waited = read_at.duration_since(arrived);
            if !cfg!(target_os = "linux") || waited >= Duration::from_millis(18) {
                return;
            }
            waits.push(waited);
        }
        panic!("no read was stamped with its arrival: {waits:?} before each read");
    }
}
