//! `vinepilot scenarios`: the built-in scenarios, listed or printed.

use super::error::{CliError, usage};
use clap::Subcommand;
use vinepilot_sim::scenario;

/// The flags of `vinepilot scenarios`.
#[derive(clap::Args, Debug)]
pub struct ScenariosArgs {
    #[command(subcommand)]
    action: Option<ScenariosAction>,
}

/// `vinepilot scenarios ...`
#[derive(Subcommand, Debug)]
enum ScenariosAction {
    /// Print a built-in scenario's TOML.
    Show {
        /// The scenario's name.
        name: String,
    },
}

/// Runs `vinepilot scenarios`.
pub fn run(a: &ScenariosArgs) -> Result<(), CliError> {
    match &a.action {
        None => {
            let width = scenario::BUILT_IN.iter().map(|(n, _)| n.len()).max();
            let width = width.unwrap_or(0);
            for (name, text) in scenario::BUILT_IN {
                let d = scenario::Scenario::parse(text, name)
                    .map(|s| s.description)
                    .unwrap_or_default();
                crate::say!("{name:<width$} {d}");
            }
            Ok(())
        }
        Some(ScenariosAction::Show { name }) => {
            let text = scenario::built_in(name).ok_or_else(|| {
                usage(format!(
                    "no built-in scenario `{name}`; `vinepilot scenarios` lists them"
                ))
            })?;
            super::out::text(text)?;
            Ok(())
        }
    }
}
