//! Posts are never trunks: the post class of a segmenter becomes post instances, listed apart
//! by `find_objects`, and no trunk point in `find_objects` or in the navigator's `find_trunks`.
use vinepilot_core::Config;
use vinepilot_core::camera::Intrinsics;
use vinepilot_core::depth::DepthImage;
use vinepilot_perception::{Rgb, Segmenter, find_objects, find_trunks};

/// Trunk scores on columns 10–15, post scores on columns 40–45, rows 5–55 of a 64×64 frame.
struct TrunkAndPost;

impl Segmenter for TrunkAndPost {
    fn name(&self) -> &'static str {
        "trunk-and-post"
    }
    fn segment(&mut self, rgb: &Rgb<'_>, out: &mut [u8]) -> Result<(), String> {
        let mut post = vec![0; out.len()];
        self.segment_classes(rgb, out, &mut post)
    }
    fn segment_classes(
        &mut self,
        rgb: &Rgb<'_>,
        trunk: &mut [u8],
        post: &mut [u8],
    ) -> Result<(), String> {
        for (i, (t, p)) in trunk.iter_mut().zip(post.iter_mut()).enumerate() {
            let (x, y) = (i as u32 % rgb.width, i as u32 / rgb.width);
            let rows = (5..=55).contains(&y);
            *t = if rows && (10..=15).contains(&x) {
                240
            } else {
                0
            };
            *p = if rows && (40..=45).contains(&x) {
                240
            } else {
                0
            };
        }
        Ok(())
    }
}

#[test]
fn a_post_instance_is_listed_apart_and_is_no_trunk() {
    let (w, h) = (64u32, 64u32);
    let rgb = vec![100u8; (3 * w * h) as usize];
    let depth = vec![2.0f32; (w * h) as usize];
    let frame = Rgb {
        width: w,
        height: h,
        data: &rgb,
    };
    let d = DepthImage::metres(&depth, w, h).unwrap();
    let cam = Intrinsics::new(60.0, 60.0, 32.0, 32.0, w, h).unwrap();
    let cfg = Config::robust().depth;
    let found = find_objects(&mut TrunkAndPost, &frame, &d, &cam, &cfg).unwrap();
    assert_eq!(found.trunks.len(), 1, "one trunk");
    assert_eq!(found.posts.len(), 1, "one post");
    assert!((10..=15).contains(&found.trunks[0].u));
    assert!((40..=45).contains(&found.posts[0].u));
    assert!((found.posts[0].depth_m - 2.0).abs() < 0.05);
    let trunks = find_trunks(&mut TrunkAndPost, &frame, &d, &cam, &cfg)
        .unwrap()
        .trunks;
    assert_eq!(trunks.len(), 1);
    assert!(
        (10..=15).contains(&trunks[0].u),
        "the post gives no trunk point"
    );
}
