//! The alarm decision: whether an update raises a left or right alarm on the page (the arrow
//! next to the vehicle). This is the one place that decides: the update record's `label`,
//! which is the model's calibrated alarm policy when its file holds one (`stream` labels its
//! updates so, `models::alarm`) and the most probable intention otherwise, when that is not
//! keep.

use spikelane_datasets::Label;

/// The alarm of an update labelled `label` (`keep`, `left` or `right`): left or right, or none.
pub fn alarm(label: &str) -> Option<Label> {
    let i = Label::NAMES.iter().position(|&n| n == label)?;
    Some(Label::ALL[i]).filter(|&l| l != Label::Keep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_labelled_turn_is_the_alarm() {
        assert_eq!(alarm("keep"), None);
        assert_eq!(alarm("left"), Some(Label::Left));
        assert_eq!(alarm("right"), Some(Label::Right));
        assert_eq!(alarm("sideways"), None);
    }
}
