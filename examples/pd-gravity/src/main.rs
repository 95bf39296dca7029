//! `pd-gravity`: slidewire's command line with one more law.

fn main() -> std::process::ExitCode {
    slidewire::cli::main(pd_gravity::registry())
}
