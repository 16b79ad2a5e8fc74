//! Builds the open body from a wheel and writes it, printing each stage and the build time:
//! `cargo run --release -p pdhuman-openbody --example build_open_body -- <wheel> <out.npz>`.

use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args_os().skip(1);
    let (Some(wheel), Some(out)) = (
        args.next().map(PathBuf::from),
        args.next().map(PathBuf::from),
    ) else {
        return Err("usage: build_open_body <anny-0.6.2-py3-none-any.whl> <out.npz>".into());
    };
    let start = Instant::now();
    let body = pdhuman_openbody::build_open_body(&wheel, &mut |line| {
        eprintln!("[{:6.2} s] {line}", start.elapsed().as_secs_f64())
    })?;
    eprintln!("[{:6.2} s] built", start.elapsed().as_secs_f64());
    body.save_npz(&out)?;
    eprintln!(
        "[{:6.2} s] wrote {}",
        start.elapsed().as_secs_f64(),
        out.display()
    );
    eprintln!("{:#?}", body.report);
    Ok(())
}
