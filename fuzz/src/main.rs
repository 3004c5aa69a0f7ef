//! `spikelane-fuzz`: runs the seeded mutation fuzzer on one or all targets (see the crate docs
//! and `fuzz/README.md`).

use spikelane_fuzz::{Options, alloc, run, targets};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[global_allocator]
static ALLOC: alloc::Counting = alloc::Counting;

const USAGE: &str = "\
usage: spikelane-fuzz [--target NAME|all] [--cases N] [--seed S] [--first-case N]
                      [--timeout-ms MS] [--memory-limit-mb MB] [--save DIR] [--save-all]
                      [--kinds] [--progress N] [--list]

  --target       ngsim, highd, windows, model, stdin or all (default all)
  --cases        cases per target (default 1000)
  --seed         seed of the run (default 18); case N of seed S is the same input everywhere
  --first-case   number of the first case (default 0): `--first-case N --cases 1` reruns case N
  --timeout-ms   time bound of one case (default 10000); a case over it is a hang
  --memory-limit-mb  abort, naming the case, when more than this is live (default 2048)
  --save         write the inputs of failing cases under DIR (with --save-all: every case)
  --kinds        list the distinct error kinds with their counts
  --progress     print a line every N cases
  --list         list the targets

Exit status: 0 when no case failed (no panic, hang, excess memory or bad message), else 1.";

fn main() -> ExitCode {
    let mut opts = Options::default();
    let mut target = String::from("all");
    let mut kinds = false;
    let mut limit_mb: usize = 2048;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |name: &str| -> Result<String, String> {
            args.next().ok_or_else(|| format!("{name} needs a value"))
        };
        let parsed: Result<(), String> = (|| {
            match a.as_str() {
                "--target" => target = value("--target")?,
                "--cases" => opts.cases = num(&value("--cases")?)?,
                "--seed" => opts.seed = num(&value("--seed")?)?,
                "--first-case" => opts.first_case = num(&value("--first-case")?)?,
                "--timeout-ms" => {
                    opts.timeout = Duration::from_millis(num(&value("--timeout-ms")?)?)
                }
                "--memory-limit-mb" => limit_mb = num(&value("--memory-limit-mb")?)? as usize,
                "--save" => opts.save = Some(PathBuf::from(value("--save")?)),
                "--save-all" => opts.save_all = true,
                "--kinds" => kinds = true,
                "--progress" => opts.progress_every = num(&value("--progress")?)?,
                "--list" => {
                    for t in targets::all() {
                        println!("{:10} {}", t.name, t.about);
                    }
                    std::process::exit(0);
                }
                "-h" | "--help" => {
                    println!("{USAGE}");
                    std::process::exit(0);
                }
                other => return Err(format!("unknown argument `{other}`")),
            }
            Ok(())
        })();
        if let Err(e) = parsed {
            eprintln!("error: {e}\n\n{USAGE}");
            return ExitCode::from(2);
        }
    }
    let chosen = if target == "all" {
        targets::all()
    } else {
        match targets::by_name(&target) {
            Some(t) => vec![t],
            None => {
                eprintln!(
                    "error: unknown target `{target}` (ngsim, highd, windows, model, stdin or all)"
                );
                return ExitCode::from(2);
            }
        }
    };
    alloc::set_limit(limit_mb << 20);
    let mut failed = false;
    for t in chosen {
        let fig = run(&t, &opts);
        println!("{}", fig.summary());
        for f in fig.failures.iter().take(20) {
            println!("  FAILED {f}");
        }
        if kinds {
            for (kind, n) in &fig.kinds {
                println!("  {n:>8}  {kind}");
            }
        }
        failed |= fig.failed() > 0;
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn num(s: &str) -> Result<u64, String> {
    s.replace('_', "")
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number"))
}
