//! The XELA column features of the LeRobot-written fixture: its `observation.state` holds
//! f_n (4) and f_x (4) computed by the fixture kit from `observation.tactile`; taxel's encoder with
//! the documented default layout must give exactly those values.

use taxel_datasets::Dataset;
use taxel_features::xela::{column_features, PatchLayout};
use taxel_test_support::fixtures;

#[test]
fn column_features_match_the_fixture() {
    let ds = Dataset::open(&fixtures().join("lerobot/tactile_push")).unwrap();
    let tactile = ds.load_f32(&["observation.tactile"]).unwrap();
    let state = ds.load_f32(&["observation.state"]).unwrap();
    let layout = PatchLayout::default();
    let (mut f_n, mut f_x) = ([0.0f32; 4], [0.0f32; 4]);
    for r in 0..tactile.rows {
        column_features(tactile.row(r), &layout, &mut f_n, &mut f_x);
        assert_eq!(&f_n, &state.row(r)[..4], "f_n of frame {r}");
        assert_eq!(&f_x, &state.row(r)[4..8], "f_x of frame {r}");
    }
}
