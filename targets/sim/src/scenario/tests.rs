//! Tests of scenario parsing: the built-ins, and errors that name file, line and column.

use super::*;

#[test]
fn every_built_in_parses_and_is_named_after_its_file() {
    for (name, text) in BUILT_IN {
        let s = Scenario::parse(text, name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(&s.name, name);
        assert!(!s.description.is_empty(), "{name} has no description");
    }
    assert!(BUILT_IN.iter().any(|(n, _)| *n == DEFAULT));
}

#[test]
fn errors_name_file_line_and_column() {
    let bad = "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[world]\nspacing_m = -0.8\n";
    let e = Scenario::parse(bad, "x.toml").unwrap_err();
    assert_eq!((e.line, e.column), (5, 13), "{e}");
    assert!(
        e.to_string().starts_with(
            "x.toml:5:13: spacing_m must be a finite number from 0.2 to 10 metres, got -0.8"
        ),
        "{e}"
    );
    let unknown = "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[world]\nspacin_m = 0.8\n";
    let e = Scenario::parse(unknown, "y.toml").unwrap_err();
    assert_eq!(e.line, 5, "{e}");
    assert!(e.message.contains("unknown field `spacin_m`"), "{e}");
    let syntax = "schema = 1\nname = \"x\nrobot = 3\n";
    let e = Scenario::parse(syntax, "z.toml").unwrap_err();
    assert_eq!(e.line, 2, "{e}");
    let e =
        Scenario::parse("schema = 2\nname = \"x\"\nrobot = \"aliengo\"\n", "s.toml").unwrap_err();
    assert!(e.message.contains("schema must be 1"), "{e}");
    let e = Scenario::parse("schema = 1\nname = \"x\"\nrobot = \"spot\"\n", "r.toml").unwrap_err();
    assert_eq!((e.line, e.column), (3, 9), "{e}");
    assert!(!e.to_string().contains('\n'), "one line: {e}");
    let style =
        "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[camera]\nrender_style = \"fild\"\n";
    let e = Scenario::parse(style, "t.toml").unwrap_err();
    assert_eq!((e.line, e.column), (5, 16), "{e}");
    assert!(e.message.contains("`lab` or `field`"), "{e}");
    assert!(!e.to_string().contains('\n'), "one line: {e}");
}

#[test]
fn missing_files_say_where_to_look() {
    let e = Scenario::load("/nonexistent/scenario.toml").unwrap_err();
    assert!(
        e.message.contains("`vinepilot scenarios` lists them"),
        "{e}"
    );
}

#[test]
fn checks_across_fields_point_at_the_key_not_at_a_comment() {
    // The field style needs the detector that renders; a comment naming the key is skipped.
    let oracle = "# render_style = \"field\" is what this tries\nschema = 1\nname = \"x\"\nrobot = \"hyqreal\"\n[camera]\n  render_style = \"field\"\n";
    let e = Scenario::parse(oracle, "o.toml").unwrap_err();
    assert_eq!((e.line, e.column), (6, 3), "{e}");
    assert!(e.message.contains("(this one is `oracle`)"), "{e}");
    assert!(!e.to_string().contains('\n'), "one line: {e}");
    let render = oracle.replace("[camera]\n", "[camera]\ndetector = \"render\"\n");
    let s = Scenario::parse(&render, "r.toml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.camera.render_style, RenderStyle::Field);
    // A key the detector would not read is refused at the line that sets it.
    let unread = format!("{render}# miss_prob is the oracle's\nmiss_prob = 0.2\n");
    let e = Scenario::parse(&unread, "u.toml").unwrap_err();
    assert_eq!((e.line, e.column), (9, 1), "{e}");
    assert!(
        e.message.contains("read only by the `oracle` detector"),
        "{e}"
    );
    // The fault that would never fire is the second one: its own line is named.
    let late = "schema = 1\nname = \"x\"\nrobot = \"hyqreal\"\nmax_time_s = 100\n[[faults]]\nkind = \"estop\"\nat_s = 10\n[[faults]]\nkind = \"estop\"\nat_s = 200\n";
    let e = Scenario::parse(late, "f.toml").unwrap_err();
    assert_eq!((e.line, e.column), (10, 1), "{e}");
    assert!(e.message.contains("at_s = 200 s would never fire"), "{e}");
}
