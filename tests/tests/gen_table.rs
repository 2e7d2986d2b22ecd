//! Prints what the machine does for every (state, stimulus) pair, as the Markdown rows of
//! `docs/mission.md`. A tool for writing the table, not a check: run with
//! `cargo test -p vinepilot-tests --test gen_table -- --ignored --nocapture`, and review every
//! row against the design before copying it into the document.
use vinepilot_core::mission::StateId;
use vinepilot_tests::{Stim, harness_in, names};

#[test]
#[ignore = "prints the observed table for review; not a check"]
fn print_observed_table() {
    for state in StateId::ALL {
        println!(
            "\n### {}\n\n| event | next state | commands |\n|---|---|---|",
            state.name()
        );
        for s in Stim::ALL {
            let mut h = harness_in(state);
            let cmds = h.fire(s);
            println!("| {} | {} | {} |", s.name(), h.state().name(), names(&cmds));
        }
    }
}
