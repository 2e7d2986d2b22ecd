//! The regression corpus of bad inputs (issue 14): every subcommand, every class of mistake
//! (data that would be lost, unbounded work, bad values, corrupt files, late checks, messages).
//! Each case must exit with code 2 and one `error: …` line of at most 300 characters (plus
//! the prefix), and leave every file of the fixture folder as it was: same names, same bytes.
//! A case that runs past a minute is a hang and fails. `VINEPILOT_SHOW_ERRORS=1` prints every
//! case's message.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_vinepilot")
}

/// Runs the binary; `None` if it ran past `limit` (it is killed).
fn run(args: &[String], limit: Duration) -> Option<std::process::Output> {
    let mut child = Command::new(bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return Some(child.wait_with_output().expect("output"));
        }
        if start.elapsed() > limit {
            child.kill().expect("kill");
            child.wait().expect("reap");
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Every file under `dir` with a checksum of its bytes (FNV-1a; sparse files by length only).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, u64)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let len = std::fs::metadata(&p).unwrap().len();
            let sum = if len > 64 << 20 {
                0
            } else {
                std::fs::read(&p)
                    .unwrap()
                    .iter()
                    .fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
                        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
                    })
            };
            out.insert(p, (len, sum));
        }
    }
    out
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG that is only a header claiming `w`×`h` pixels of `depth`-bit `colour` type.
fn png_header(w: u32, h: u32, depth: u8, colour: u8) -> Vec<u8> {
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([depth, colour, 0, 0, 0]);
    let mut v = b"\x89PNG\r\n\x1a\n".to_vec();
    v.extend(13u32.to_be_bytes());
    v.extend(&ihdr);
    v.extend(crc32(&ihdr).to_be_bytes());
    // An empty IDAT chunk, so a decoder has the whole header and asks for pixels next.
    v.extend(0u32.to_be_bytes());
    v.extend(b"IDAT");
    v.extend(crc32(b"IDAT").to_be_bytes());
    v
}

fn npy(shape: &str, descr: &str, data: usize) -> Vec<u8> {
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut v = b"\x93NUMPY\x01\x00".to_vec();
    v.extend((h.len() as u16).to_le_bytes());
    v.extend(h.as_bytes());
    v.extend(vec![0u8; data]);
    v
}

fn sparse(p: &Path, len: u64) {
    std::fs::File::create(p).unwrap().set_len(len).unwrap();
}

const HEAD: &str = "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n";

/// The fixture folder: good inputs to be misused, and bad ones.
fn fixtures(f: &Path) {
    std::fs::create_dir_all(f.join("data")).unwrap();
    let mut rgb = image::RgbImage::from_pixel(64, 48, image::Rgb([120, 120, 120]));
    for y in 20..36 {
        for x in 10..18 {
            rgb.put_pixel(x, y, image::Rgb([220, 30, 25]));
        }
    }
    rgb.save(f.join("rgb.png")).unwrap();
    rgb.save(f.join("a.jpg")).unwrap();
    rgb.save(f.join("a.png")).unwrap();
    rgb.save(f.join("data/a.jpg")).unwrap();
    image::GrayImage::from_pixel(64, 48, image::Luma([0]))
        .save(f.join("data/a_mask.png"))
        .unwrap();
    image::GrayImage::from_pixel(32, 24, image::Luma([0]))
        .save(f.join("small_mask.png"))
        .unwrap();
    let depth =
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_pixel(64, 48, image::Luma([2000]));
    depth.save(f.join("depth.png")).unwrap();
    image::GrayImage::from_pixel(64, 48, image::Luma([9]))
        .save(f.join("depth8.png"))
        .unwrap();
    let jpg = std::fs::read(f.join("a.jpg")).unwrap();
    std::fs::write(f.join("cut.jpg"), &jpg[..jpg.len() / 2]).unwrap();
    std::fs::write(f.join("cut90.jpg"), &jpg[..jpg.len() * 9 / 10]).unwrap();
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_pixel(32, 24, image::Luma([2000]))
        .save(f.join("depth-small.png"))
        .unwrap();
    let png = std::fs::read(f.join("rgb.png")).unwrap();
    std::fs::write(f.join("cut.png"), &png[..png.len() - 40]).unwrap();
    std::fs::write(f.join("huge.png"), png_header(20_000, 20_000, 8, 2)).unwrap();
    std::fs::write(f.join("huge16.png"), png_header(20_000, 20_000, 16, 0)).unwrap();
    std::fs::write(f.join("huge.npy"), npy("(20000, 20000)", "<f4", 64)).unwrap();
    std::fs::write(f.join("f8.npy"), npy("(48, 64)", "<f8", 48 * 64 * 8)).unwrap();
    std::fs::write(f.join("short.npy"), npy("(48, 64)", "<f4", 100)).unwrap();
    std::fs::write(f.join("three.npy"), npy("(48, 64, 3)", "<f4", 48 * 64 * 12)).unwrap();
    std::fs::write(f.join("not-an-image.jpg"), b"hello, not a JPEG").unwrap();
    std::fs::write(f.join("empty.bin"), b"").unwrap();
    let cam = |name: &str, text: &str| std::fs::write(f.join(name), text).unwrap();
    cam(
        "camera.json",
        r#"{"width": 64, "height": 48, "K": [50, 0, 32, 0, 50, 24, 0, 0, 1]}"#,
    );
    cam(
        "cam-nan.yaml",
        "width: 64\nheight: 48\nK: [.nan, 0, 32, 0, 50, 24, 0, 0, 1]\n",
    );
    cam(
        "cam-tiny-f.json",
        r#"{"width": 64, "height": 48, "K": [1e-300, 0, 32, 0, 50, 24, 0, 0, 1]}"#,
    );
    cam(
        "cam-neg-f.json",
        r#"{"width": 64, "height": 48, "K": [-50, 0, 32, 0, 50, 24, 0, 0, 1]}"#,
    );
    cam(
        "cam-wide.json",
        r#"{"width": 4294967936, "height": 48, "K": [50, 0, 32, 0, 50, 24, 0, 0, 1]}"#,
    );
    cam(
        "cam-zero.json",
        r#"{"width": 0, "height": 48, "K": [50, 0, 32, 0, 50, 24, 0, 0, 1]}"#,
    );
    cam(
        "cam-8.json",
        r#"{"width": 64, "height": 48, "K": [50, 0, 32, 0, 50, 24, 0, 0]}"#,
    );
    cam(
        "cam-cx.json",
        r#"{"width": 64, "height": 48, "K": [50, 0, 900, 0, 50, 24, 0, 0, 1]}"#,
    );
    cam(
        "cam-str.json",
        r#"{"width": "64", "height": 48, "K": [50, 0, 32, 0, 50, 24, 0, 0, 1]}"#,
    );
    cam("cam-nok.json", r#"{"width": 64, "height": 48}"#);
    cam("cam-bad.json", "{not json or yaml: [");
    cam(
        "cam-big-size.json",
        r#"{"width": 640, "height": 480, "K": [500, 0, 320, 0, 500, 240, 0, 0, 1]}"#,
    );
    sparse(&f.join("cam-huge.yaml"), 5 << 20);
    std::fs::write(
        f.join("garbage.onnx"),
        b"\x08\x01garbage that is no protobuf",
    )
    .unwrap();
    sparse(&f.join("huge.onnx"), 600 << 20);
    sparse(&f.join("huge.vplog"), 300 << 20);
    std::fs::write(
        f.join("scene.toml"),
        format!("{HEAD}[world]\nvines_per_row = 3\n"),
    )
    .unwrap();
    let mut big = HEAD.to_string();
    while big.len() < 2 << 20 {
        big.push_str("# a comment line that makes the file large, larger than any scenario\n");
    }
    std::fs::write(f.join("big.toml"), big).unwrap();
    std::fs::write(
        f.join("longkey.toml"),
        format!("{HEAD}[world]\n{} = 1\n", "k".repeat(10 << 20)),
    )
    .unwrap();
    std::fs::write(
        f.join("key500k.toml"),
        format!("{HEAD}[world]\n{} = 1\n", "k".repeat(500_000)),
    )
    .unwrap();
    std::fs::write(f.join("binary.toml"), [0u8, 159, 146, 150, 255, 0, 1]).unwrap();
    std::fs::create_dir_all(f.join("folder.toml")).unwrap();
    // An event log and its command stream, recorded by the binary itself.
    let tmp = f.with_extension("rec");
    let o = Command::new(bin())
        .args([
            "sim",
            "--scenario",
            "hyqreal-lab",
            "--trials",
            "1",
            "--no-timing",
        ])
        .arg("--out")
        .arg(&tmp)
        .arg("--record")
        .arg(f.join("run.vplog"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(bin())
        .arg("replay")
        .arg(f.join("run.vplog"))
        .arg("--out")
        .arg(f.join("run.cmds"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::hard_link(f.join("run.vplog"), f.join("link.vplog")).unwrap();
    let log = std::fs::read(f.join("run.vplog")).unwrap();
    std::fs::write(f.join("cut.vplog"), &log[..log.len() / 2]).unwrap();
    let mut flipped = log.clone();
    let mid = flipped.len() / 3;
    flipped[mid] ^= 0x5a;
    std::fs::write(f.join("flipped.vplog"), flipped).unwrap();
    std::fs::write(
        f.join("random.vplog"),
        (0..4096u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
            .collect::<Vec<_>>(),
    )
    .unwrap();
    // A folder of a user's that is not vinepilot's output folder.
    std::fs::create_dir_all(f.join("mine")).unwrap();
    std::fs::write(f.join("mine/report.json"), b"{\"mine\": true}").unwrap();
    std::fs::write(f.join("mine/notes.txt"), b"keep me").unwrap();
    std::fs::write(f.join("mine/trunks.json"), b"[]").unwrap();
    std::fs::write(f.join("mine/scene-00000.jpg"), b"my own picture").unwrap();
}

/// The scenario-file cases: (name, TOML after the common head).
const SCENARIOS: &[(&str, &str)] = &[
    ("vines 1e9", "[world]\nvines_per_row = 1000000000\n"),
    ("vines 0", "[world]\nvines_per_row = 0\n"),
    ("vines -1", "[world]\nvines_per_row = -1\n"),
    ("vines past u32", "[world]\nvines_per_row = 4294967936\n"),
    ("vines float", "[world]\nvines_per_row = 2.5\n"),
    ("aisles 0", "[world]\naisles = 0\n"),
    ("aisles 1e3", "[world]\naisles = 1000\n"),
    ("spacing 0", "[world]\nspacing_m = 0\n"),
    ("spacing -0.8", "[world]\nspacing_m = -0.8\n"),
    ("spacing nan", "[world]\nspacing_m = nan\n"),
    ("spacing inf", "[world]\nspacing_m = inf\n"),
    ("spacing 1e308", "[world]\nspacing_m = 1e308\n"),
    ("spacing text", "[world]\nspacing_m = \"wide\"\n"),
    ("row spacing 1e-6", "[world]\nrow_spacing_m = 1e-6\n"),
    ("row spacing 100", "[world]\nrow_spacing_m = 100.0\n"),
    ("jitter -1", "[world]\njitter_m = -1.0\n"),
    ("jitter past half spacing", "[world]\njitter_m = 0.45\n"),
    ("missing 1.5", "[world]\nmissing = 1.5\n"),
    ("missing nan", "[world]\nmissing = nan\n"),
    ("posts -1", "[world]\nposts_every = -1\n"),
    ("posts 1e6", "[world]\nposts_every = 1000000\n"),
    ("bend 1.5", "[world]\nbend_rad = 1.5\n"),
    (
        "object x nan",
        "[world]\nobjects = [{ x_m = nan, y_m = 1.0, kind = \"vine\" }]\n",
    ),
    (
        "object y inf",
        "[world]\nobjects = [{ x_m = 1.0, y_m = inf, kind = \"vine\" }]\n",
    ),
    (
        "object y 1e308",
        "[world]\nobjects = [{ x_m = 1.0, y_m = 1e308, kind = \"vine\" }]\n",
    ),
    (
        "object kind",
        "[world]\nobjects = [{ x_m = 1.0, y_m = 1.0, kind = \"tree\" }]\n",
    ),
    (
        "object missing y",
        "[world]\nobjects = [{ x_m = 1.0, kind = \"vine\" }]\n",
    ),
    ("world kind", "[world]\nkind = \"post-office\"\n"),
    (
        "render width past u32",
        "[camera]\nrender_width_px = 4294967936\n",
    ),
    ("render width 10", "[camera]\nrender_width_px = 10\n"),
    ("range 0", "[camera]\nrange_m = 0\n"),
    ("range 1e9", "[camera]\nrange_m = 1e9\n"),
    ("frame hz 0", "[camera]\nframe_hz = 0\n"),
    ("frame hz 1e4", "[camera]\nframe_hz = 10000\n"),
    ("depth noise -1", "[camera]\ndepth_noise_m = -1\n"),
    ("hole fraction 2", "[camera]\nhole_fraction = 2\n"),
    (
        "false positives 1e9",
        "[camera]\nfalse_positives_per_frame = 1e9\n",
    ),
    ("fog -1", "[camera]\nfog_visibility_m = -1\n"),
    ("detector", "[camera]\ndetector = \"magic\"\n"),
    ("task 0", "[task]\nduration_s = 0\n"),
    ("task 1e9", "[task]\nduration_s = 1e9\n"),
    ("task nan", "[task]\nduration_s = nan\n"),
    ("fault at -1", "[[faults]]\nkind = \"estop\"\nat_s = -1\n"),
    ("fault at 1e9", "[[faults]]\nkind = \"estop\"\nat_s = 1e9\n"),
    ("fault kind", "[[faults]]\nkind = \"meteor\"\nat_s = 1\n"),
    (
        "fault count 0",
        "[[faults]]\nkind = \"goal-failure\"\nat_s = 1\ncount = 0\n",
    ),
    (
        "fault count 1e6",
        "[[faults]]\nkind = \"goal-failure\"\nat_s = 1\ncount = 1000000\n",
    ),
    (
        "fault jump 1e9",
        "[[faults]]\nkind = \"odometry-jump\"\nat_s = 1\njump_m = 1e9\n",
    ),
    (
        "fault slip nan",
        "[[faults]]\nkind = \"slip\"\nat_s = 1\ndx_m = nan\n",
    ),
    (
        "fault turn 10",
        "[[faults]]\nkind = \"slip\"\nat_s = 1\ndyaw_rad = 10\n",
    ),
    (
        "fault duration -1",
        "[[faults]]\nkind = \"camera-loss\"\nat_s = 1\nduration_s = -1\n",
    ),
    ("sensor drop 2", "[sensor_faults.camera]\ndrop = 2\n"),
    (
        "sensor delay 1e9",
        "[sensor_faults.camera]\ndelay_s = 1e9\n",
    ),
    (
        "sensor pose delay",
        "[sensor_faults.odometry]\ndelay = 0.1\n",
    ),
    ("drift -1", "[odometry]\nheading_drift_rad_per_m = -1\n"),
    ("scale drift 5", "[odometry]\nscale_drift = 5\n"),
    ("trials 0", "trials = 0\n"),
    ("trials 1e6", "trials = 1000000\n"),
    ("max time 0", "max_time_s = 0\n"),
    ("max time 1e9", "max_time_s = 1e9\n"),
    ("max time inf", "max_time_s = inf\n"),
    ("unknown key", "[world]\nvines = 3\n"),
    (
        "duplicate key",
        "[world]\nspacing_m = 0.8\nspacing_m = 0.9\n",
    ),
    ("unknown section", "[weather]\nrain = true\n"),
];

/// The command-line cases: (name, arguments; `{F}` is the fixture folder, `{O}` a fresh
/// output folder outside it).
const CASES: &[(&str, &str)] = &[
    // Data that would be lost.
    (
        "replay out = compare",
        "replay {F}/run.vplog --out {F}/run.cmds --compare {F}/run.cmds",
    ),
    (
        "replay out = log",
        "replay {F}/run.vplog --out {F}/run.vplog",
    ),
    (
        "replay out = log by another path",
        "replay {F}/run.vplog --out {F}/data/../run.vplog",
    ),
    (
        "replay out = log by hard link",
        "replay {F}/run.vplog --out {F}/link.vplog",
    ),
    (
        "replay out exists",
        "replay {F}/run.vplog --out {F}/run.cmds",
    ),
    (
        "sim record = scenario",
        "sim --scenario {F}/scene.toml --record {F}/scene.toml --out {O}",
    ),
    (
        "sim record exists",
        "sim --scenario {F}/scene.toml --record {F}/rgb.png --out {O}",
    ),
    (
        "sim record = report",
        "sim --scenario {F}/scene.toml --record {O}/report.json --out {O}",
    ),
    (
        "sim out = user's folder",
        "sim --scenario {F}/scene.toml --out {F}/mine",
    ),
    (
        "segment onto a dataset's masks",
        "segment {F}/data/a.jpg --out {F}/data",
    ),
    (
        "segment two images one mask",
        "segment {F}/a.jpg {F}/a.png --out {O}",
    ),
    (
        "detect out = user's folder",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --colour --out {F}/mine",
    ),
    (
        "render-scenes into user's folder",
        "render-scenes --out {F}/mine --count 1",
    ),
    // Output paths that cannot be used.
    (
        "sim out is a file",
        "sim --scenario {F}/scene.toml --out {F}/rgb.png",
    ),
    (
        "sim out under a file",
        "sim --scenario {F}/scene.toml --out {F}/rgb.png/sub",
    ),
    (
        "sim out unwritable",
        "sim --scenario {F}/scene.toml --out /proc/vinepilot-out",
    ),
    (
        "sim record in missing folder",
        "sim --scenario {F}/scene.toml --record {F}/nope/x.vplog --out {O}",
    ),
    (
        "sim record is a folder",
        "sim --scenario {F}/scene.toml --record {F}/data --out {O}",
    ),
    (
        "sim record unwritable",
        "sim --scenario {F}/scene.toml --record /proc/x.vplog --out {O}",
    ),
    (
        "detect out is a file",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --colour --out {F}/rgb.png",
    ),
    (
        "segment out is a file",
        "segment {F}/a.jpg --out {F}/rgb.png",
    ),
    (
        "replay out in missing folder",
        "replay {F}/run.vplog --out {F}/nope/x.cmds",
    ),
    (
        "replay out is a folder",
        "replay {F}/run.vplog --out {F}/data",
    ),
    (
        "render-scenes out is a file",
        "render-scenes --out {F}/rgb.png --count 1",
    ),
    // Unbounded work.
    ("sim threads 1e5", "sim --threads 100000 --out {O}"),
    ("sim trials 1e5", "sim --trials 100001 --out {O}"),
    ("demo frames 4e9", "demo --frames 4000000000"),
    (
        "render-scenes count 1e7",
        "render-scenes --out {O} --count 10000000",
    ),
    ("sim scenario 2 MB", "sim --scenario {F}/big.toml --out {O}"),
    (
        "detect huge npy header",
        "detect --rgb {F}/rgb.png --depth {F}/huge.npy --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect huge png header",
        "detect --rgb {F}/huge.png --depth {F}/depth.png --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect huge depth png header",
        "detect --rgb {F}/rgb.png --depth {F}/huge16.png --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect huge model",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --model {F}/huge.onnx --out {O}",
    ),
    (
        "detect huge camera file",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-huge.yaml --colour --out {O}",
    ),
    ("replay huge log", "replay {F}/huge.vplog --out {O}/x.cmds"),
    ("segment huge png", "segment {F}/huge.png --out {O}"),
    // Bad values on the command line.
    ("sim trials 0", "sim --trials 0 --out {O}"),
    ("sim trials text", "sim --trials many --out {O}"),
    ("sim seed -1", "sim --seed -1 --out {O}"),
    ("sim method", "sim --method magic --out {O}"),
    (
        "sim unknown scenario",
        "sim --scenario no-such-scenario --out {O}",
    ),
    (
        "sim compare and record",
        "sim --compare --record {O}/x.vplog --out {O}",
    ),
    ("demo frames 0", "demo --frames 0"),
    ("demo vines 0", "demo --vines 0"),
    ("demo vines 31", "demo --vines 31"),
    ("demo spacing 0", "demo --spacing-m 0"),
    ("demo spacing nan", "demo --spacing-m nan"),
    ("demo aisle inf", "demo --aisle-m inf"),
    ("demo noise -1", "demo --noise-m=-1"),
    ("render-scenes count 0", "render-scenes --out {O} --count 0"),
    (
        "render-scenes width 10",
        "render-scenes --out {O} --width 10",
    ),
    (
        "render-scenes fog 2",
        "render-scenes --out {O} --fog-share 2",
    ),
    (
        "detect yolo conf 2",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --yolo {Y} --yolo-conf 2 --out {O}",
    ),
    (
        "detect yolo classes 99999",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --yolo {Y} --yolo-classes 99999 --out {O}",
    ),
    (
        "detect depth scale 0",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --colour --depth-scale 0 --out {O}",
    ),
    (
        "detect depth scale nan",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --colour --depth-scale nan --out {O}",
    ),
    (
        "detect colour and model",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --colour --model {F}/garbage.onnx --out {O}",
    ),
    ("scenarios show unknown", "scenarios show nope"),
    ("unknown subcommand", "fly"),
    ("no subcommand", ""),
    // Camera files.
    (
        "camera NaN in K",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-nan.yaml --colour --out {O}",
    ),
    (
        "camera fx 1e-300",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-tiny-f.json --colour --out {O}",
    ),
    (
        "camera fx negative",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-neg-f.json --colour --out {O}",
    ),
    (
        "camera width past u32",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-wide.json --colour --out {O}",
    ),
    (
        "camera width 0",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-zero.json --colour --out {O}",
    ),
    (
        "camera 8 numbers",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-8.json --colour --out {O}",
    ),
    (
        "camera cx outside",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-cx.json --colour --out {O}",
    ),
    (
        "camera width text",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-str.json --colour --out {O}",
    ),
    (
        "camera no K",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-nok.json --colour --out {O}",
    ),
    (
        "camera not parsable",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-bad.json --colour --out {O}",
    ),
    (
        "camera missing",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/nope.json --colour --out {O}",
    ),
    (
        "camera other size",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/cam-big-size.json --colour --out {O}",
    ),
    (
        "camera empty",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/empty.bin --colour --out {O}",
    ),
    // Corrupt and wrong files.
    (
        "detect cut jpeg",
        "detect --rgb {F}/cut.jpg --depth {F}/depth.png --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect jpeg cut at 90 %",
        "detect --rgb {F}/cut90.jpg --depth {F}/depth.png --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "segment jpeg cut at 90 %",
        "segment {F}/cut90.jpg --out {O}",
    ),
    (
        "detect cut png",
        "detect --rgb {F}/cut.png --depth {F}/depth.png --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect not an image",
        "detect --rgb {F}/not-an-image.jpg --depth {F}/depth.png --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect rgb missing",
        "detect --rgb {F}/nope.png --depth {F}/depth.png --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect 8-bit depth",
        "detect --rgb {F}/rgb.png --depth {F}/depth8.png --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect depth other size",
        "detect --rgb {F}/rgb.png --depth {F}/depth-small.png --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect npy f8",
        "detect --rgb {F}/rgb.png --depth {F}/f8.npy --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect npy short",
        "detect --rgb {F}/rgb.png --depth {F}/short.npy --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect npy 3-D",
        "detect --rgb {F}/rgb.png --depth {F}/three.npy --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect npy empty",
        "detect --rgb {F}/rgb.png --depth {F}/empty.bin --camera {F}/camera.json --colour --out {O}",
    ),
    (
        "detect garbage model",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --model {F}/garbage.onnx --out {O}",
    ),
    (
        "detect garbage yolo",
        "detect --rgb {F}/rgb.png --depth {F}/depth.png --camera {F}/camera.json --yolo {F}/garbage.onnx --out {O}",
    ),
    ("segment cut jpeg", "segment {F}/cut.jpg --out {O}"),
    (
        "segment not an image",
        "segment {F}/not-an-image.jpg --out {O}",
    ),
    ("segment missing", "segment {F}/nope.jpg --out {O}"),
    (
        "segment garbage model",
        "segment {F}/a.jpg --model {F}/garbage.onnx --out {O}",
    ),
    ("seg-eval missing", "seg-eval --dataset {F}/nope"),
    ("seg-eval a file", "seg-eval --dataset {F}/rgb.png"),
    ("seg-eval no pairs", "seg-eval --dataset {F}/mine"),
    (
        "seg-eval missing model",
        "seg-eval --dataset {F}/data --model {F}/nope.onnx",
    ),
    ("replay cut log", "replay {F}/cut.vplog --out {O}/x.cmds"),
    (
        "replay flipped log",
        "replay {F}/flipped.vplog --out {O}/x.cmds",
    ),
    (
        "replay random log",
        "replay {F}/random.vplog --out {O}/x.cmds",
    ),
    ("replay empty log", "replay {F}/empty.bin --out {O}/x.cmds"),
    ("replay log is a folder", "replay {F}/data --out {O}/x.cmds"),
    (
        "replay missing log",
        "replay {F}/nope.vplog --out {O}/x.cmds",
    ),
    (
        "replay compare missing",
        "replay {F}/run.vplog --out {O}/x.cmds --compare {F}/nope.cmds",
    ),
    (
        "sim scenario binary",
        "sim --scenario {F}/binary.toml --out {O}",
    ),
    (
        "sim scenario folder",
        "sim --scenario {F}/folder.toml --out {O}",
    ),
    (
        "sim scenario 10 MB key",
        "sim --scenario {F}/longkey.toml --out {O}",
    ),
    (
        "sim scenario empty",
        "sim --scenario {F}/empty.bin --out {O}",
    ),
    (
        "sim scenario 500 kB key",
        "sim --scenario {F}/key500k.toml --out {O}",
    ),
];

#[test]
fn every_bad_input_is_refused_with_exit_2_in_one_line_and_no_file_changes() {
    let root = std::env::temp_dir().join(format!("vinepilot-bad-{}", std::process::id()));
    if root.exists() {
        std::fs::remove_dir_all(&root).unwrap();
    }
    let f = root.join("fixtures");
    fixtures(&f);
    for (name, text) in SCENARIOS {
        std::fs::write(
            f.join(format!("sc-{}.toml", name.replace(' ', "-"))),
            format!("{HEAD}{text}"),
        )
        .unwrap();
    }
    let yolo = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/yolo/tiny-yoloseg.onnx");
    let mut cases: Vec<(String, Vec<String>)> = Vec::new();
    for (name, _) in SCENARIOS {
        let p = f.join(format!("sc-{}.toml", name.replace(' ', "-")));
        cases.push((
            format!("scenario: {name}"),
            vec!["sim".into(), "--scenario".into(), p.display().to_string()],
        ));
    }
    for (i, (name, args)) in CASES.iter().enumerate() {
        // An empty folder: each case's own, outside the fixtures.
        let o = root.join(format!("out-{i}"));
        std::fs::create_dir_all(&o).unwrap();
        let args = args
            .replace("{F}", &f.display().to_string())
            .replace("{O}", &o.display().to_string())
            .replace("{Y}", &yolo.display().to_string());
        cases.push((
            name.to_string(),
            args.split_whitespace().map(String::from).collect(),
        ));
    }
    assert!(cases.len() >= 100, "{} cases", cases.len());
    let mut failures = Vec::new();
    for (name, mut args) in cases {
        if args.first().is_some_and(|a| a == "sim") && !args.iter().any(|a| a == "--out") {
            args.push("--out".into());
            args.push(root.join("out-sim").display().to_string());
        }
        let before = snapshot(&f);
        let Some(out) = run(&args, Duration::from_secs(60)) else {
            failures.push(format!("{name}: still running after 60 s (a hang)"));
            continue;
        };
        let err = String::from_utf8_lossy(&out.stderr);
        let line = err.trim_end();
        if std::env::var_os("VINEPILOT_SHOW_ERRORS").is_some() {
            eprintln!("{name:40} {line}");
        }
        if out.status.code() != Some(2) {
            failures.push(format!(
                "{name}: exit {:?}, expected 2: {line}",
                out.status.code()
            ));
        }
        if line.lines().count() != 1 || !line.starts_with("error: ") || line.contains("panicked") {
            failures.push(format!("{name}: not one `error:` line: {line:?}"));
        }
        if line.chars().count() > 320 {
            failures.push(format!("{name}: {} characters", line.chars().count()));
        }
        let after = snapshot(&f);
        if after != before {
            let changed: Vec<_> = after
                .iter()
                .filter(|(p, s)| before.get(*p) != Some(s))
                .map(|(p, _)| p.display().to_string())
                .chain(
                    before
                        .keys()
                        .filter(|p| !after.contains_key(*p))
                        .map(|p| p.display().to_string()),
                )
                .collect();
            failures.push(format!("{name}: changed {changed:?}"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn what_is_legal_runs_keeps_name_bytes_and_reuses_its_own_folder() {
    let root = std::env::temp_dir().join(format!("vinepilot-legal-{}", std::process::id()));
    if root.exists() {
        std::fs::remove_dir_all(&root).unwrap();
    }
    std::fs::create_dir_all(&root).unwrap();
    let s = |v: &[&str]| v.iter().map(|a| a.to_string()).collect::<Vec<_>>();
    let ok = |args: Vec<String>| {
        let o = run(&args, Duration::from_secs(120)).expect("no hang");
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    // The command's own folder is reused: the second run replaces its files.
    let out = root.join("out").display().to_string();
    for _ in 0..2 {
        ok(s(&[
            "sim",
            "--scenario",
            "hyqreal-lab",
            "--trials",
            "1",
            "--out",
            &out,
        ]));
    }
    // A user's folder only with --force, and only the command's files change.
    let mine = root.join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("report.json"), b"old").unwrap();
    std::fs::write(mine.join("notes.txt"), b"keep me").unwrap();
    let m = mine.display().to_string();
    ok(s(&[
        "sim",
        "--scenario",
        "hyqreal-lab",
        "--trials",
        "1",
        "--out",
        &m,
        "--force",
    ]));
    assert_ne!(std::fs::read(mine.join("report.json")).unwrap(), b"old");
    assert_eq!(std::fs::read(mine.join("notes.txt")).unwrap(), b"keep me");
    #[cfg(unix)]
    {
        // Names that are not UTF-8 keep their bytes: two images, two masks.
        use std::os::unix::ffi::OsStrExt;
        let img = image::RgbImage::from_pixel(64, 48, image::Rgb([120, 90, 60]));
        let mut paths = Vec::new();
        for stem in [&b"\xffa"[..], &b"\xfeb"[..]] {
            let mut name = stem.to_vec();
            name.extend_from_slice(b".png");
            let p = root.join(std::ffi::OsStr::from_bytes(&name));
            img.save_with_format(&p, image::ImageFormat::Png).unwrap();
            paths.push(p);
        }
        let masks = root.join("masks");
        let mut cmd = Command::new(bin());
        cmd.arg("segment").args(&paths).arg("--out").arg(&masks);
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for stem in [&b"\xffa"[..], &b"\xfeb"[..]] {
            let mut name = stem.to_vec();
            name.extend_from_slice(b"_mask.png");
            assert!(masks.join(std::ffi::OsStr::from_bytes(&name)).exists());
        }
    }
    std::fs::remove_dir_all(&root).unwrap();
}
