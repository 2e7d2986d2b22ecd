//! Exhaustive state-transition test: `docs/mission.md`'s table against the real machine.
//!
//! For every state (entered along `vinepilot_tests::path_to`) and every stimulus, the machine's
//! next state and the kinds of the commands it emits must equal the table's row. The test fails
//! if a (state, event) pair has no row, if a row names an unknown state or event, or if the
//! machine has a state the table lacks.
use std::collections::BTreeMap;
use vinepilot_core::mission::StateId;
use vinepilot_tests::{Stim, harness_in, names};

const DOC: &str = include_str!("../../docs/mission.md");

/// (state, event) -> (next state, commands), from the `### State` sections of the table.
fn parse() -> BTreeMap<(String, String), (String, String)> {
    let table = DOC
        .split("## Transition table")
        .nth(1)
        .expect("the doc has a transition table");
    let mut rows = BTreeMap::new();
    let mut state: Option<String> = None;
    for line in table.lines() {
        if let Some(s) = line.strip_prefix("### ") {
            state = Some(s.trim().to_string());
            continue;
        }
        let cells: Vec<&str> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        if cells.len() != 3 || cells[0] == "event" || cells[0].starts_with("---") {
            continue;
        }
        let st = state.clone().expect("rows come under a state heading");
        let dup = rows.insert(
            (st.clone(), cells[0].to_string()),
            (cells[1].to_string(), cells[2].to_string()),
        );
        assert!(dup.is_none(), "duplicate row ({st}, {})", cells[0]);
    }
    rows
}

#[test]
fn the_table_covers_every_state_and_event_and_nothing_else() {
    let rows = parse();
    let states: Vec<&str> = StateId::ALL.iter().map(|s| s.name()).collect();
    for ((st, ev), (next, _)) in &rows {
        assert!(
            states.contains(&st.as_str()),
            "the table has a state the machine lacks: {st}"
        );
        assert!(
            states.contains(&next.as_str()),
            "row ({st}, {ev}) goes to an unknown state {next}"
        );
        assert!(
            Stim::from_name(ev).is_some(),
            "row ({st}, {ev}) has an unknown event"
        );
    }
    for st in StateId::ALL {
        for s in Stim::ALL {
            assert!(
                rows.contains_key(&(st.name().to_string(), s.name().to_string())),
                "no row for ({}, {})",
                st.name(),
                s.name()
            );
        }
    }
    assert_eq!(rows.len(), StateId::ALL.len() * Stim::ALL.len());
}

#[test]
fn the_machine_does_what_every_row_says() {
    let rows = parse();
    let mut checked = 0;
    let mut wrong = Vec::new();
    for st in StateId::ALL {
        for s in Stim::ALL {
            let (want_next, want_cmds) = &rows[&(st.name().to_string(), s.name().to_string())];
            let mut h = harness_in(st);
            let cmds = h.fire(s);
            let (got_next, got_cmds) = (h.state().name(), names(&cmds));
            if got_next != want_next || got_cmds != *want_cmds {
                wrong.push(format!(
                    "({}, {}): table says {want_next} [{want_cmds}], machine does {got_next} [{got_cmds}]",
                    st.name(),
                    s.name()
                ));
            }
            checked += 1;
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {checked} pairs differ:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
    assert_eq!(checked, 9 * 18);
    println!("checked {checked} (state, event) pairs");
}
