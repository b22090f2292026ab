//! `hvac-setpoint`: the command-line front of the library. Each subcommand
//! lives in `src/cli/`; this file only parses, dispatches and turns the
//! result into the exit status (`cli::exit_code`: 0, 1 or 2).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = hvac_setpoint::cli::Cli::parse();
    let result = hvac_setpoint::cli::run(cli);
    let code = hvac_setpoint::cli::exit_code(&result);
    if let Err(e) = &result
        && !hvac_setpoint::cli::is_broken_pipe(e)
    {
        let kind = if code == 1 { "warning" } else { "error" };
        eprintln!("hvac-setpoint: {kind}: {}", hvac_setpoint::cli::error_text(e));
    }
    ExitCode::from(code)
}
