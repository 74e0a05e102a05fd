//! Publishes events to a running `tp2p monitor` (Terminal 2 of `examples/ipc/README.md`):
//! one vocabulary id per argument, one every 500 ms.
//!
//! ```sh
//! cargo run -p tp2p-examples --example ipc_event_publisher -- --task kitchen 0 0 1
//! ```

use std::time::Duration;

use tp2p_ipc::{Node, Task, Wait};

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn core::error::Error>> {
    tp2p_ipc::init_logging();
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let task = if args.first().map(String::as_str) == Some("--task") && args.len() > 1 {
        let t = args.remove(1);
        args.remove(0);
        Task::new(&t)?
    } else {
        Task::default()
    };
    let ids = args
        .iter()
        .map(|a| a.parse::<u16>().map_err(|e| format!("event id {a:?}: {e}")))
        .collect::<Result<Vec<_>, _>>()?;
    let node = Node::new("tp2p-example-publisher")?;
    let mut events = node.event_publisher(&task)?;
    let progress = node.progress_subscriber(&task, Wait::Blocking)?;
    for (i, id) in ids.into_iter().enumerate() {
        if i > 0 {
            std::thread::sleep(Duration::from_millis(500));
        }
        let e = events.emit(id)?;
        println!("sent {e:?}");
        // Waiting for the monitor's answer also keeps the sample alive until it is read.
        match progress.recv_timeout(Duration::from_secs(2))? {
            Some(p) => println!("  -> progress {}/{}", p.value.progress, p.value.length),
            None => println!("  -> no progress (is `tp2p monitor --task {task}` running?)"),
        }
    }
    Ok(())
}
