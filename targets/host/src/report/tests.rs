//! The statistics of known numbers.
use super::*;

#[test]
fn stats_of_known_numbers() {
    let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]);
    assert_eq!((s.n, s.mean, s.max), (4, Some(2.5), Some(4.0)));
    assert_eq!(s.std, Some(1.118));
    assert_eq!(s.p95, Some(4.0));
    let e = Stats::of(&[]);
    assert_eq!((e.n, e.mean), (0, None));
}
