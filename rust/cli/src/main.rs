use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

fn main() {
    let flag = Arc::new(AtomicBool::new(false));
    let f = Arc::clone(&flag);
    // Without a handler Ctrl-C still ends the process, just less tidily.
    let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
    let code = stochpore_cli::main_with(std::env::args_os().collect(), &mut || {
        flag.load(Ordering::SeqCst)
    });
    std::process::exit(code);
}
