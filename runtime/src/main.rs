fn main() {
    eprintln!("coop: no subcommands yet");
    std::process::exit(2);
}
