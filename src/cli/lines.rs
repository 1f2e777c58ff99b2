//! Worker processes that answer in lines (`plan sweep`'s workers, `--jobs`'s start workers): a
//! child started with piped standard input and output, every line it writes forwarded to one
//! channel as `Event::Line(index, line)`, then `Event::Closed(index)` when its output ends.

use std::io::{BufRead, BufReader};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;

/// What a worker's reader thread sends: a line it wrote, or that its output closed.
pub(crate) enum Event {
    Line(usize, String),
    Closed(usize),
}

/// Starts `command` as worker `index` (its standard error shared with this process), with a
/// thread sending its output lines to `events`; the child and its standard input.
pub(crate) fn spawn(
    command: &mut Command,
    index: usize,
    events: &mpsc::Sender<Event>,
) -> std::io::Result<(Child, Option<ChildStdin>)> {
    command.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::inherit());
    let mut child = command.spawn()?;
    crate::cli::signals::adopt(&child);
    let stdout = child.stdout.take().expect("piped");
    let events = events.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if events.send(Event::Line(index, line)).is_err() {
                return;
            }
        }
        let _ = events.send(Event::Closed(index));
    });
    let stdin = child.stdin.take();
    Ok((child, stdin))
}
