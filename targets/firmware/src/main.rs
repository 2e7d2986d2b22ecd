//! The vinepilot co-processor image, as run under QEMU (`cargo xtask qemu`).
//!
//! `qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -semihosting-config
//! enable=on,target=native,arg=vinepilot-firmware,arg=LOG,arg=CMDS -kernel IMAGE`: the image
//! reads the event log LOG (`.vplog`, from `vinepilot sim --record`) through semihosting, runs
//! it through the core's replay loop (the navigator the host runs, built from the log's
//! header), writes the command stream to CMDS, and exits 0. A bad log is reported on the
//! semihosting stderr as one `error: …` line, and the image exits 1; so does a panic. defmt logs
//! go to the semihosting stdout (decode them with `defmt-print -e IMAGE`).
//!
//! On a real board the same navigator runs behind [`vinepilot_firmware::Link`] instead
//! (`docs/firmware.md`). Built for the host, this binary only says how to build it.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(not(target_os = "none"))]
fn main() {
    println!(
        "vinepilot-firmware is an image for thumbv7em-none-eabihf: build and run it with `cargo xtask qemu`"
    );
}

#[cfg(target_os = "none")]
mod image {
    use core::fmt::Write as _;
    use cortex_m_rt::entry;
    use defmt_semihosting as _;
    use semihosting::io::{Read as _, Write as _};
    use semihosting::{fs, process};
    use vinepilot_core::wire::{Replay, ReplayError, Summary};

    /// Bytes of the semihosting command line.
    const ARGS_BUF: usize = 512;
    /// Bytes read from the log at a time.
    const CHUNK: usize = 512;
    /// Longest path, bytes.
    const PATH_MAX: usize = 255;

    /// Why the image could not finish.
    enum Fail {
        Usage,
        Io(&'static str, semihosting::io::Error),
        Replay(ReplayError),
    }

    impl core::fmt::Display for Fail {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            match self {
                Fail::Usage => f.write_str(
                    "usage: semihosting arguments NAME LOG CMDS (paths of at most 255 bytes)",
                ),
                Fail::Io(what, e) => write!(f, "{what}: {e:?}"),
                Fail::Replay(e) => write!(f, "{e}"),
            }
        }
    }

    /// `s` with a terminating NUL, for the semihosting file calls.
    fn c_path(s: &str) -> Result<heapless::String<{ PATH_MAX + 1 }>, Fail> {
        let mut p = heapless::String::new();
        p.push_str(s).map_err(|_| Fail::Usage)?;
        p.push('\0').map_err(|_| Fail::Usage)?;
        Ok(p)
    }

    fn cstr(p: &heapless::String<{ PATH_MAX + 1 }>) -> Result<&core::ffi::CStr, Fail> {
        core::ffi::CStr::from_bytes_with_nul(p.as_bytes()).map_err(|_| Fail::Usage)
    }

    fn run() -> Result<Summary, Fail> {
        let args = semihosting::experimental::env::args::<ARGS_BUF>()
            .map_err(|e| Fail::Io("reading the semihosting arguments", e))?;
        let mut it = (&args).into_iter();
        let _name = it.next();
        let log = it.next().and_then(Result::ok).ok_or(Fail::Usage)?;
        let out = it.next().and_then(Result::ok).ok_or(Fail::Usage)?;
        let (log, out) = (c_path(log)?, c_path(out)?);
        let mut input = fs::File::open(cstr(&log)?).map_err(|e| Fail::Io("opening the log", e))?;
        let mut output = fs::File::create(cstr(&out)?)
            .map_err(|e| Fail::Io("creating the command stream", e))?;
        // The replay (and its navigator with the 64-trunk table) lives in static RAM, where
        // `cargo xtask size` counts it.
        let replay = cortex_m::singleton!(: Replay = Replay::new()).ok_or(Fail::Usage)?;
        let mut sink = |frame: &[u8]| output.write_all(frame).map_err(|_| ());
        let mut buf = [0u8; CHUNK];
        loop {
            let n = input
                .read(&mut buf)
                .map_err(|e| Fail::Io("reading the log", e))?;
            let Some(piece) = buf.get(..n).filter(|p| !p.is_empty()) else {
                break;
            };
            replay.push(piece, &mut sink).map_err(Fail::Replay)?;
        }
        replay.finish(&mut sink).map_err(Fail::Replay)
    }

    #[entry]
    fn main() -> ! {
        match run() {
            Ok(s) => {
                defmt::info!(
                    "replayed {=u32} events: {=u32} command frames, final state {}",
                    s.events,
                    s.command_frames,
                    s.final_state
                );
                process::exit(0)
            }
            Err(e) => {
                let mut line = heapless::String::<160>::new();
                let _ = write!(line, "{e}");
                defmt::error!("{=str}", line.as_str());
                semihosting::eprintln!("error: {}", line.as_str());
                process::exit(1)
            }
        }
    }

    #[panic_handler]
    fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
        defmt::error!("panic: {}", defmt::Display2Format(info));
        semihosting::eprintln!("panic: {}", info);
        process::exit(1)
    }
}
