//! The bad-input corpus's fixture folder ([`super`], issue 14): good inputs to be misused and
//! bad ones, made from scratch on every run (images and masks, depth images and arrays, scenario
//! and camera files, recordings, models, sparse giants, links and pipes, earlier output
//! folders), with the small encoders they need (a PNG's
//! header and CRC, stored deflate blocks, `.npy`), and the snapshot of a folder's files and
//! bytes that shows a refused command left it as it was.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::bin;

/// Every file under `dir` with a checksum of its bytes (FNV-1a; sparse files by length only).
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, u64)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let m = std::fs::symlink_metadata(&p).unwrap();
            if m.is_dir() {
                stack.push(p);
                continue;
            }
            if m.file_type().is_symlink() {
                let to = std::fs::read_link(&p).unwrap();
                out.insert(p, (u64::MAX, to.as_os_str().len() as u64));
                continue;
            }
            if !m.is_file() {
                // A pipe: reading it would block; its existence is what counts.
                out.insert(p, (u64::MAX - 1, 0));
                continue;
            }
            let len = m.len();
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

/// `data` as a zlib stream of stored (uncompressed) deflate blocks.
fn deflate_stored(data: &[u8]) -> Vec<u8> {
    let mut v = vec![0x78, 0x01];
    let chunks: Vec<&[u8]> = data.chunks(65_535).collect();
    for (i, c) in chunks.iter().enumerate() {
        v.push(u8::from(i + 1 == chunks.len()));
        let n = c.len() as u16;
        v.extend(n.to_le_bytes());
        v.extend((!n).to_le_bytes());
        v.extend(*c);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for &x in data {
        a = (a + u32::from(x)) % 65_521;
        b = (b + a) % 65_521;
    }
    v.extend(((b << 16) | a).to_be_bytes());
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

pub const HEAD: &str = "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n";

/// The fixture folder: good inputs to be misused, and bad ones.
pub fn fixtures(f: &Path) {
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
    // A folder with the names `sim` writes but no mark; a marked one holding a link out.
    std::fs::create_dir_all(f.join("prev")).unwrap();
    std::fs::write(f.join("prev/report.json"), b"{\"user\": 1}").unwrap();
    std::fs::write(f.join("prev/map.svg"), b"<svg/>").unwrap();
    std::fs::create_dir_all(f.join("own")).unwrap();
    std::fs::write(f.join("own/.vinepilot-out"), b"").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(f.join("rgb.png"), f.join("own/report.json")).unwrap();
    // Parser bombs: deep nesting, alias expansion, a PNG whose data is cut.
    std::fs::write(f.join("deep.yaml"), format!("K: {}", "[".repeat(60_000))).unwrap();
    let mut lol = String::from(
        "a: &a [\"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\", \"lol\"]\n",
    );
    for (p, c) in "abcdefgh".chars().zip("bcdefghi".chars()) {
        lol += &format!("{c}: &{c} [{}]\n", vec![format!("*{p}"); 9].join(", "));
    }
    lol += "K: *i\nwidth: 64\nheight: 48\n";
    std::fs::write(f.join("lol.yaml"), lol).unwrap();
    std::fs::write(
        f.join("deep.toml"),
        format!("{HEAD}[world]\nobjects = {}\n", "[".repeat(500_000)),
    )
    .unwrap();
    let mut bomb = png_header(4096, 4096, 16, 6);
    bomb.truncate(bomb.len() - 12);
    let row: Vec<u8> = std::iter::once(0u8)
        .chain([0x12u8, 0x34].repeat(4 * 4096))
        .collect();
    let mut idat = b"IDAT".to_vec();
    idat.extend(deflate_stored(&row.repeat(64)));
    bomb.extend(((idat.len() - 4) as u32).to_be_bytes());
    bomb.extend(&idat);
    bomb.extend(crc32(&idat).to_be_bytes());
    std::fs::write(f.join("bomb.png"), bomb).unwrap();
    // Found in review: a marker that is a link to an input, another command's folder, pipes,
    // hard links, a wide alias expansion, a long log of zeros, control characters.
    std::fs::create_dir_all(f.join("linked")).unwrap();
    std::fs::write(f.join("linked/report.json"), b"mine").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(f.join("scene.toml"), f.join("linked/.vinepilot-out")).unwrap();
    let o = Command::new(bin())
        .args(["render-scenes", "--count", "1", "--width", "64", "--out"])
        .arg(f.join("scenes"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sim_marker = "vinepilot output folder\nsim\n";
    for d in ["ownpipe", "ownlink", "ownrec"] {
        std::fs::create_dir_all(f.join(d)).unwrap();
        std::fs::write(f.join(d).join(".vinepilot-out"), sim_marker).unwrap();
    }
    #[cfg(unix)]
    {
        let fifo = |p: &Path| {
            let o = Command::new("mkfifo").arg(p).output().expect("mkfifo runs");
            assert!(o.status.success());
        };
        fifo(&f.join("pipe"));
        fifo(&f.join("ownpipe/report.json"));
    }
    std::fs::hard_link(f.join("rgb.png"), f.join("ownlink/report.json")).unwrap();
    std::fs::write(f.join("ownrec/notes.txt"), b"keep me").unwrap();
    let mut wide = format!("a: &a [{}]\nb: [", vec!["0"; 16_000].join(","));
    wide += &vec!["*a"; 10_000].join(",");
    wide += "]\nK: [50, 0, 32, 0, 50, 24, 0, 0, 1]\nwidth: 64\nheight: 48\n";
    std::fs::write(f.join("wide-alias.yaml"), wide).unwrap();
    sparse(&f.join("zeros.vplog"), 100 << 20);
    std::fs::write(
        f.join("ctrl.toml"),
        format!("{HEAD}[world]\n\"x\\r\\u001b[2K\" = 1\n"),
    )
    .unwrap();
    std::fs::write(
        f.join("late-fault.toml"),
        format!("{HEAD}max_time_s = 10\n[[faults]]\nkind = \"estop\"\nat_s = 20\n"),
    )
    .unwrap();
    // A folder of a user's that is not vinepilot's output folder.
    std::fs::create_dir_all(f.join("mine")).unwrap();
    std::fs::write(f.join("mine/report.json"), b"{\"mine\": true}").unwrap();
    std::fs::write(f.join("mine/notes.txt"), b"keep me").unwrap();
    std::fs::write(f.join("mine/trunks.json"), b"[]").unwrap();
    std::fs::write(f.join("mine/scene-00000.jpg"), b"my own picture").unwrap();
}
