//! The `turboray` command line. Exit codes: 0 success, 2 bad input, 1 anything else.

use clap::Parser;
use std::process::ExitCode;
use turboray_cli::commands::{Cli, NAMES};

/// `turboray SCENE.ray OUT.png` is the thesis's own form of `render`.
fn rewrite_thesis_form(args: Vec<String>) -> Vec<String> {
    if args.len() == 3 && !args[1].starts_with('-') && !NAMES.contains(&args[1].as_str()) {
        return vec![
            args[0].clone(),
            "render".into(),
            args[1].clone(),
            "-o".into(),
            args[2].clone(),
        ];
    }
    args
}

fn main() -> ExitCode {
    let args = rewrite_thesis_form(std::env::args().collect());
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match std::panic::catch_unwind(move || cli.command.run()) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(f)) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
        Err(_) => {
            eprintln!(
                "error: internal error (a bug): please report it with the input that caused it"
            );
            ExitCode::from(1)
        }
    }
}
