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

/// `turboray` alone opens the billiard game in a terminal, as the thesis's program opens on
/// its table; without a terminal it prints the help.
fn no_arguments(args: Vec<String>) -> Option<Vec<String>> {
    use std::io::IsTerminal;
    if args.len() != 1 {
        return Some(args);
    }
    if std::io::stdout().is_terminal() && std::io::stdin().is_terminal() {
        return Some(vec![args[0].clone(), "billiard".into()]);
    }
    let _ = <Cli as clap::CommandFactory>::command().print_help();
    None
}

/// The build's baseline (`.cargo/config.toml`) needs SSE4.2 and POPCNT: a CPU without
/// them gets a message instead of an illegal instruction.
fn cpu_supported() -> bool {
    #[cfg(target_arch = "x86_64")]
    if !(is_x86_feature_detected!("sse4.2") && is_x86_feature_detected!("popcnt")) {
        say(
            "error: this build needs an x86-64-v2 CPU (SSE4.2, POPCNT); rebuild with \
             RUSTFLAGS=\"-C target-cpu=x86-64\" for an older one",
        );
        return false;
    }
    true
}

/// One line on stderr, which may be a terminal that hung up (`eprintln!` would panic).
fn say(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{line}");
}

fn main() -> ExitCode {
    if !cpu_supported() {
        return ExitCode::from(1);
    }
    let Some(args) = no_arguments(std::env::args().collect()) else {
        return ExitCode::from(2);
    };
    let args = rewrite_thesis_form(args);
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
            say(&format!("error: {}", f.message));
            ExitCode::from(f.code)
        }
        Err(_) => {
            say("error: internal error (a bug): please report it with the input that caused it");
            ExitCode::from(1)
        }
    }
}
