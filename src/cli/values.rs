//! The closed sets of choices on the command line, as `clap` value enums, and their
//! conversions into the library and pipeline types (which know nothing of `clap`). Each
//! variant's spelling is its kebab-case name unless noted; the tests check that every spelling
//! is the library's own name for it.

use crate::pipeline::{Format, Subset};
use clap::ValueEnum;
use spikelane_datasets::Split;
use spikelane_datasets::split::SplitKind;
use spikelane_models::{Balance, ResetMode};

/// `--format`: a recording format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    Highd,
    Ngsim,
}

impl From<FormatArg> for Format {
    fn from(v: FormatArg) -> Format {
        match v {
            FormatArg::Highd => Format::Highd,
            FormatArg::Ngsim => Format::Ngsim,
        }
    }
}

/// `--worker K/N` of `stream --nats`: worker `K` of `N` (`0 <= K < N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WorkerSlot {
    pub k: u32,
    pub n: u32,
}

impl std::str::FromStr for WorkerSlot {
    type Err = String;

    fn from_str(s: &str) -> Result<WorkerSlot, String> {
        let parsed = s
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((k, n)) if k < n => Ok(WorkerSlot { k, n }),
            _ => Err(format!(
                "expected K/N with 0 <= K < N (e.g. 0/2), got `{s}`"
            )),
        }
    }
}

/// `--split` of `eval` and `profile`: one split of the windows, or all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SubsetArg {
    Train,
    Val,
    Test,
    All,
}

impl From<SubsetArg> for Subset {
    fn from(v: SubsetArg) -> Subset {
        match v {
            SubsetArg::Train => Subset::Split(Split::Train),
            SubsetArg::Val => Subset::Split(Split::Val),
            SubsetArg::Test => Subset::Split(Split::Test),
            SubsetArg::All => Subset::All,
        }
    }
}

/// `--split` of `extract`: how windows are assigned to splits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SplitKindArg {
    Vehicle,
    Recording,
    Time,
    /// Random windows, the paper's protocol (leaks vehicles across splits).
    Random,
    /// Every window in `test`.
    None,
}

impl From<SplitKindArg> for SplitKind {
    fn from(v: SplitKindArg) -> SplitKind {
        match v {
            SplitKindArg::Vehicle => SplitKind::Vehicle,
            SplitKindArg::Recording => SplitKind::Recording,
            SplitKindArg::Time => SplitKind::Time,
            SplitKindArg::Random => SplitKind::RandomWindowsPaperProtocol,
            SplitKindArg::None => SplitKind::None,
        }
    }
}

/// `--balance`: class balancing of the training loss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BalanceArg {
    None,
    Undersample,
    Weights,
}

impl From<BalanceArg> for Balance {
    fn from(v: BalanceArg) -> Balance {
        match v {
            BalanceArg::None => Balance::None,
            BalanceArg::Undersample => Balance::Undersample,
            BalanceArg::Weights => Balance::Weights,
        }
    }
}

/// `--model` of `train`: the model kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelKindArg {
    Snn,
    Esn,
    Lstm,
}

/// `--reset`: the SNN's reset mechanism.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ResetArg {
    Subtract,
    Zero,
    None,
}

impl From<ResetArg> for ResetMode {
    fn from(v: ResetArg) -> ResetMode {
        match v {
            ResetArg::Subtract => ResetMode::Subtract,
            ResetArg::Zero => ResetMode::Zero,
            ResetArg::None => ResetMode::None,
        }
    }
}

/// `--surrogate`: the SNN's surrogate gradient (its parameter has its own flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SurrogateArg {
    Atan,
    FastSigmoid,
}

/// `--encoder` of `profile`: the input encoding (its parameters have their own flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EncoderArg {
    Direct,
    Delta,
    Rate,
    Latency,
    Population,
}

/// `--encoder` of `stream`: how each model step enters the engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StreamEncoderArg {
    Direct,
    Delta,
}

/// `--to` of `export`, `--from` of `import`: a model interchange format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InterchangeArg {
    Nir,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spelling(v: impl ValueEnum) -> String {
        v.to_possible_value()
            .expect("no variant is skipped")
            .get_name()
            .to_string()
    }

    #[test]
    fn spellings_are_the_library_names() {
        for v in FormatArg::value_variants() {
            assert_eq!(spelling(*v), Format::from(*v).name());
        }
        for v in SubsetArg::value_variants() {
            assert_eq!(spelling(*v), Subset::from(*v).name());
        }
        for v in SplitKindArg::value_variants() {
            assert_eq!(spelling(*v), SplitKind::from(*v).name());
        }
        let kinds: Vec<String> = ModelKindArg::value_variants()
            .iter()
            .map(|v| spelling(*v))
            .collect();
        assert_eq!(kinds, ["snn", "esn", "lstm"]);
        assert_eq!(spelling(SurrogateArg::FastSigmoid), "fast-sigmoid");
    }
}
