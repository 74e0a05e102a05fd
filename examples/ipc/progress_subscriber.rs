//! Prints the progress of a running `tp2p monitor` (Terminal 3 of `examples/ipc/README.md`),
//! sleeping on iceoryx2's event service between samples.
//!
//! ```sh
//! cargo run -p tp2p-examples --example ipc_progress_subscriber -- --task kitchen
//! ```

use std::time::Duration;

use tp2p_ipc::{Node, Task, Wait};

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn core::error::Error>> {
    tp2p_ipc::init_logging();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let task = match args.as_slice() {
        [flag, t] if flag == "--task" => Task::new(t)?,
        _ => Task::default(),
    };
    let node = Node::new("tp2p-example-subscriber")?;
    let progress = node.progress_subscriber(&task, Wait::Blocking)?;
    println!("waiting for {}", task.progress_service());
    loop {
        if let Some(r) = progress.recv_timeout(Duration::from_secs(1))? {
            let p = r.value;
            println!(
                "received: seq {} event {} progress {}/{} score {:.6} reward {:+} flags {:#06b}",
                p.seq,
                p.event,
                p.progress,
                p.length,
                p.score(),
                p.reward,
                p.flags
            );
        }
    }
}
