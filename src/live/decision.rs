//! The alarm decision: whether an update raises a left or right alarm on the page (the arrow
//! next to the vehicle). This is the one place that decides; until the project has a decision
//! policy it is the most probable intention, when that is not keep.

use spikelane_datasets::{Label, N_CLASSES};
use spikelane_models::metrics::argmax;

/// The alarm of an update with probabilities `p` (keep, left, right): left or right, or none.
pub fn alarm(p: &[f32; N_CLASSES]) -> Option<Label> {
    Some(Label::ALL[argmax(p)]).filter(|&l| l != Label::Keep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_most_probable_turn_is_the_alarm() {
        assert_eq!(alarm(&[0.5, 0.3, 0.2]), None);
        assert_eq!(alarm(&[0.3, 0.5, 0.2]), Some(Label::Left));
        assert_eq!(alarm(&[0.1, 0.2, 0.7]), Some(Label::Right));
    }
}
