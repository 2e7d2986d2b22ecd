//! The policy on real folders: inputs and outputs that clash, existing files and `--force`,
//! marks, links.
use super::*;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vp-paths-{name}-{}", std::process::id()));
    if d.exists() {
        std::fs::remove_dir_all(&d).unwrap();
    }
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn an_output_that_is_an_input_or_another_output_is_refused() {
    let d = tmp("same");
    let log = d.join("x.vplog");
    std::fs::write(&log, b"log").unwrap();
    let mut p = Paths::new("test", true);
    p.input("LOG", &log).unwrap();
    p.out_file("--out", &d.join("sub/../x.vplog")).unwrap();
    let e = p.check().unwrap_err();
    assert!(e.to_string().contains("is the input LOG"), "{e}");
    let hard = d.join("hard.vplog");
    std::fs::hard_link(&log, &hard).unwrap();
    let mut p = Paths::new("test", true);
    p.input("LOG", &log).unwrap();
    p.out_file("--out", &hard).unwrap();
    assert!(p.check().is_err(), "a hard link is the same file");
    let mut p = Paths::new("test", false);
    p.out_file("--a", &d.join("o")).unwrap();
    p.out_file("--b", &d.join("./o")).unwrap();
    assert!(
        p.check()
            .unwrap_err()
            .to_string()
            .contains("would both write")
    );
    assert_eq!(std::fs::read(&log).unwrap(), b"log");
}

#[test]
fn existing_files_need_force_except_in_the_commands_own_folder() {
    let d = tmp("own");
    let names = [OsString::from("report.json")];
    std::fs::write(d.join("report.json"), b"old").unwrap();
    std::fs::write(d.join("notes.txt"), b"mine").unwrap();
    let mut p = Paths::new("test", false);
    p.out_dir(&d, &names).unwrap();
    assert!(p.check().unwrap_err().to_string().contains("--force"));
    std::fs::remove_file(d.join("notes.txt")).unwrap();
    let mut p = Paths::new("test", false);
    p.out_dir(&d, &names).unwrap();
    assert!(
        p.check().is_err(),
        "a folder of the same names is no proof: no marker"
    );
    std::fs::write(d.join(MARKER), b"").unwrap();
    let mut p = Paths::new("test", false);
    p.out_dir(&d, &names).unwrap();
    assert!(p.check().is_err(), "an empty marker is not the command's");
    std::fs::write(d.join(MARKER), format!("{MARK_HEAD}\nother\n")).unwrap();
    let mut p = Paths::new("test", false);
    p.out_dir(&d, &names).unwrap();
    assert!(
        p.check().is_err(),
        "another command's folder is not this one's"
    );
    std::fs::write(d.join(MARKER), format!("{MARK_HEAD}\ntest\n")).unwrap();
    let mut p = Paths::new("test", false);
    p.out_dir(&d, &names).unwrap();
    p.check().unwrap();
    assert_eq!(std::fs::read(d.join("report.json")).unwrap(), b"old");
    let fresh = tmp("fresh");
    let mut p = Paths::new("test", false);
    p.out_dir(&fresh, &names).unwrap();
    p.check().unwrap();
    assert!(
        fresh.join(MARKER).exists(),
        "an empty folder becomes the command's own"
    );
    let file = d.join("report.json");
    let mut p = Paths::new("test", false);
    assert!(p.out_dir(&file, &names).is_err(), "a file is not a folder");
}

#[test]
fn links_are_never_written_through_and_folders_are_shared_between_commands() {
    let d = tmp("links");
    std::fs::write(d.join("input.png"), b"input").unwrap();
    #[cfg(unix)]
    {
        let out = d.join("out");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join(MARKER), format!("{MARK_HEAD}\ntest\n")).unwrap();
        std::os::unix::fs::symlink(d.join("input.png"), out.join("overlay.png")).unwrap();
        let mut p = Paths::new("test", true);
        p.out_dir(&out, &["overlay.png".into()]).unwrap();
        assert!(p.check().unwrap_err().to_string().contains("symbolic link"));
        assert_eq!(std::fs::read(d.join("input.png")).unwrap(), b"input");
        // `..` after a link goes where the kernel goes.
        std::fs::create_dir_all(d.join("a/b")).unwrap();
        std::os::unix::fs::symlink(d.join("a/b"), d.join("l")).unwrap();
        assert_eq!(resolve(&d.join("l/../x")), resolve(&d.join("a/x")));
    }
    // sim's folder: detect may add its files, and then owns them too.
    let shared = d.join("shared");
    let mut p = Paths::new("sim", false);
    p.out_dir(&shared, &["report.json".into()]).unwrap();
    p.check().unwrap();
    std::fs::write(shared.join("report.json"), b"r").unwrap();
    for _ in 0..2 {
        let mut p = Paths::new("detect", false);
        p.out_dir(&shared, &["trunks.json".into()]).unwrap();
        p.check().unwrap();
        std::fs::write(shared.join("trunks.json"), b"t").unwrap();
    }
    assert_eq!(mark_of(&shared).unwrap(), ["sim", "detect"]);
    // An output file that is the folder, or ends in a slash, is refused up front.
    let mut p = Paths::new("sim", false);
    p.out_dir(&shared, &["report.json".into()]).unwrap();
    p.out_file("--record", &shared).unwrap_err();
    p.out_file("--record", &d.join("x.vplog/")).unwrap_err();
    p.out_file("--record", &d.join("sub/../shared")).unwrap();
    assert!(p.check().unwrap_err().to_string().contains("output folder"));
}
