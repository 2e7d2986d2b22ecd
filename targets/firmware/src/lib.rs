#![no_std]
#![deny(unsafe_code)]
#![warn(missing_docs)]
//! # vinepilot-firmware
//!
//! The co-processor side of vinepilot. The navigator is the core's
//! ([`vinepilot_core::Navigator`]) and the loop around it is the core's too
//! ([`vinepilot_core::wire::Replay`]), so the image decides exactly what the host decides; this
//! crate only connects that loop to bytes:
//!
//! - [`Server`]: the navigator behind any [`vinepilot_hal::Link`] (a byte stream to the
//!   companion), carrying the framed messages of [`vinepilot_core::wire`] in both directions;
//!   [`SerialLink`] is that `Link` over a serial port's [`embedded_io`] traits, for a real board
//!   (`docs/firmware.md`);
//! - the binary (`src/main.rs`, bare-metal targets only): under QEMU, a recorded log read by
//!   semihosting and the command stream written back (`cargo xtask qemu`).

use vinepilot_core::wire::{Replay, WireStats};
use vinepilot_hal::{ErrorKind, Link};

/// Bytes read from the link at a time.
pub const READ_CHUNK: usize = 64;

/// A [`Link`] over a serial port: anything that implements [`embedded_io`]'s `Read`, `Write`
/// and `ReadReady` (board HALs do for their UARTs: embassy, esp-hal, the stm32 HALs via
/// `embedded-io` adapters). Reads never block: with no byte ready, `read` returns 0.
pub struct SerialLink<P>(pub P);

/// A serial port error, kept with its [`ErrorKind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SerialError(pub embedded_io::ErrorKind);

impl vinepilot_hal::Error for SerialError {
    fn kind(&self) -> ErrorKind {
        match self.0 {
            embedded_io::ErrorKind::TimedOut => ErrorKind::Timeout,
            embedded_io::ErrorKind::NotConnected
            | embedded_io::ErrorKind::BrokenPipe
            | embedded_io::ErrorKind::ConnectionReset
            | embedded_io::ErrorKind::ConnectionAborted => ErrorKind::Disconnected,
            embedded_io::ErrorKind::InvalidData => ErrorKind::InvalidData,
            embedded_io::ErrorKind::Interrupted | embedded_io::ErrorKind::OutOfMemory => {
                ErrorKind::Busy
            }
            _ => ErrorKind::Other,
        }
    }
}

fn serial_error(e: impl embedded_io::Error) -> SerialError {
    SerialError(e.kind())
}

impl<P: embedded_io::Read + embedded_io::Write + embedded_io::ReadReady> Link for SerialLink<P> {
    type Error = SerialError;

    fn write(&mut self, bytes: &[u8]) -> Result<usize, SerialError> {
        self.0.write(bytes).map_err(serial_error)
    }

    fn read(&mut self, buf: &mut [u8]) -> Result<usize, SerialError> {
        if !self.0.read_ready().map_err(serial_error)? {
            return Ok(0);
        }
        self.0.read(buf).map_err(serial_error)
    }
}

/// The navigator behind a [`Link`]: the companion sends a
/// [`LogHeader`](vinepilot_core::wire::LogHeader) frame (its hello, with the configuration) and
/// then [`Uplink`](vinepilot_core::wire::Uplink) events; each step's commands go back as one
/// [`Downlink`](vinepilot_core::wire::Downlink) frame. Bad frames and sequence gaps are counted
/// and skipped ([`Server::wire_stats`]). The loop is the core's ([`Replay::live`]), the one the
/// host and the QEMU image run on recorded logs.
pub struct Server<L> {
    link: L,
    session: Replay,
}

impl<L: Link> Server<L> {
    /// A server on `link`, waiting for the companion's header.
    pub fn new(link: L) -> Self {
        Self {
            link,
            session: Replay::live(),
        }
    }

    /// Reads what the link has (never waits for it), handles it, and writes the replies
    /// (waiting until the link has taken them). Returns the bytes read; call it from the main
    /// loop or the UART interrupt's task.
    pub fn poll(&mut self) -> Result<usize, L::Error> {
        let mut buf = [0u8; READ_CHUNK];
        let n = self.link.read(&mut buf)?;
        let Self { link, session } = self;
        let mut failed = None;
        let mut sink = |frame: &[u8]| {
            let mut rest = frame;
            while !rest.is_empty() {
                match link.write(rest) {
                    Ok(k) => rest = rest.get(k..).unwrap_or(&[]),
                    Err(e) => {
                        failed = Some(e);
                        return Err(());
                    }
                }
            }
            Ok(())
        };
        // A live session fails only when its sink does, which `failed` holds.
        let _ = session.push(buf.get(..n).unwrap_or(&[]), &mut sink);
        match failed {
            Some(e) => Err(e),
            None => Ok(n),
        }
    }

    /// The frame counters: frames decoded, and bad frames and gaps by kind.
    pub fn wire_stats(&self) -> WireStats {
        self.session.wire_stats()
    }

    /// The session (its navigator, once the header came).
    pub fn session(&self) -> &Replay {
        &self.session
    }

    /// The link.
    pub fn link(&self) -> &L {
        &self.link
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;
    use vinepilot_core::wire::{
        Decoder, Downlink, LogHeader, MAX_FRAME, Uplink, WireEvent, encode,
    };
    use vinepilot_core::{Config, Instant, Navigator, Observation, Pose2};

    /// A serial port: reads come from `rx` in pieces of 7 bytes, writes go to `tx`.
    struct Port {
        rx: Vec<u8>,
        at: usize,
        tx: Vec<u8>,
    }

    impl embedded_io::ErrorType for Port {
        type Error = embedded_io::ErrorKind;
    }
    impl embedded_io::ReadReady for Port {
        fn read_ready(&mut self) -> Result<bool, Self::Error> {
            Ok(self.at < self.rx.len())
        }
    }
    impl embedded_io::Read for Port {
        fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
            let n = buf.len().min(7).min(self.rx.len() - self.at);
            buf[..n].copy_from_slice(&self.rx[self.at..self.at + n]);
            self.at += n;
            Ok(n)
        }
    }
    impl embedded_io::Write for Port {
        fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
            self.tx.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> Result<(), Self::Error> {
            Ok(())
        }
    }

    fn frame<T: serde::Serialize>(seq: u32, m: &T) -> Vec<u8> {
        let mut b = [0u8; MAX_FRAME];
        let n = encode(seq, m, &mut b).unwrap();
        b[..n].to_vec()
    }

    #[test]
    fn the_link_answers_each_step_as_the_navigator_does() {
        let cfg = Config::robust();
        let mut events = std::vec![
            Uplink {
                time: Instant::ZERO,
                event: WireEvent::Pose(Pose2::new(0.0, 0.0, 0.0))
            },
            Uplink {
                time: Instant::ZERO,
                event: WireEvent::Start
            },
        ];
        for k in 1..20u64 {
            let t = Instant::from_millis(100 * k);
            let mut batch = heapless::Vec::new();
            for i in 0..4 {
                batch
                    .push(Observation::new(0.8 * i as f32 + 0.5, 1.25, t, 0.9))
                    .unwrap();
                batch
                    .push(Observation::new(0.8 * i as f32 + 0.5, -1.25, t, 0.9))
                    .unwrap();
            }
            events.push(Uplink {
                time: t,
                event: WireEvent::Observations {
                    depth_ok: true,
                    batch,
                },
            });
        }
        // Line noise first, then the hello, then the events.
        let mut rx = std::vec![0x42, 0x17, 0x00];
        rx.extend(frame(0, &LogHeader::new(cfg)));
        for (i, up) in events.iter().enumerate() {
            rx.extend(frame(i as u32 + 1, up));
        }
        let mut link = Server::new(SerialLink(Port {
            rx,
            at: 0,
            tx: Vec::new(),
        }));
        let mut polls = 0;
        while link.poll().unwrap() > 0 {
            polls += 1;
        }
        assert!(polls > 10, "7 bytes a read");
        assert_eq!(link.poll(), Ok(0), "nothing ready: no wait");

        let mut nav = Navigator::new(cfg).unwrap();
        let mut expected = Vec::new();
        for (i, up) in events.iter().enumerate() {
            let cmds = nav.step(up.time, &up.event.as_event());
            if !cmds.is_empty() {
                expected.push(Downlink::commands(i as u32 + 1, cmds));
            }
        }
        let mut dec = Decoder::new();
        let got: Vec<Downlink> = link
            .link()
            .0
            .tx
            .iter()
            .filter_map(|&b| dec.feed::<Downlink>(b))
            .map(|r| r.unwrap().msg)
            .collect();
        assert!(!expected.is_empty());
        assert_eq!(got, expected);
        assert_eq!(link.wire_stats().frames, events.len() as u32 + 1);
        assert_eq!(
            link.wire_stats().cobs_errors
                + link.wire_stats().length_errors
                + link.wire_stats().crc_errors,
            1
        );
    }
}
