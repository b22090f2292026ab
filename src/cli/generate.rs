//! `hvac-setpoint generate`: the manual pages and shell completions, made
//! from the same clap definitions as `--help` (`clap_mangen`,
//! `clap_complete`), so they can never disagree with the program. The
//! README's install steps put them in place.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, CommandFactory, Subcommand, ValueEnum};

#[derive(Debug, Subcommand)]
pub enum GenerateCommand {
    /// Write the manual pages into DIR: hvac-setpoint.1 and one page per
    /// subcommand (hvac-setpoint-serve.1, …).
    Man(ManArgs),
    /// Print the completion script for SHELL on stdout.
    Completions {
        #[arg(value_enum)]
        shell: Shell,
    },
}

#[derive(Debug, Args)]
pub struct ManArgs {
    /// The folder to write the pages into (it must exist), e.g.
    /// /usr/local/share/man/man1.
    pub dir: PathBuf,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Shell {
    Bash,
    Zsh,
    Fish,
}

pub fn run(cmd: GenerateCommand) -> anyhow::Result<()> {
    let mut top = super::Cli::command();
    match cmd {
        GenerateCommand::Man(a) => {
            anyhow::ensure!(a.dir.is_dir(), "{}: no such folder; create it first", a.dir.display());
            top.build();
            let mut pages = vec![("hvac-setpoint".to_string(), top.clone())];
            for sub in top.get_subcommands().filter(|s| s.get_name() != "help") {
                pages.push((format!("hvac-setpoint-{}", sub.get_name()), sub.clone()));
            }
            for (name, cmd) in pages {
                let path = a.dir.join(format!("{name}.1"));
                let mut bytes = Vec::new();
                clap_mangen::Man::new(cmd).title(name.clone()).render(&mut bytes)?;
                std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
            }
            Ok(())
        }
        GenerateCommand::Completions { shell } => {
            let mut out = super::stdout();
            let generator = match shell {
                Shell::Bash => clap_complete::Shell::Bash,
                Shell::Zsh => clap_complete::Shell::Zsh,
                Shell::Fish => clap_complete::Shell::Fish,
            };
            clap_complete::generate(generator, &mut top, "hvac-setpoint", &mut out);
            std::io::Write::flush(&mut out)?;
            Ok(())
        }
    }
}
