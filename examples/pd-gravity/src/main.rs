//! `pd-gravity`: slidewire's command line with one more law and one more plant.

fn main() -> std::process::ExitCode {
    slidewire::cli::main_with(pd_gravity::registry(), pd_gravity::plants())
}
