//! The bucket rasterizer: space-time samples, watertight triangle setup, depth
//! test, reconstruction filters and the film.
//!
//! A frame is split into square buckets ([`BucketGrid`]). Each bucket generates the
//! space-time samples of its pixels plus a margin of the filter radius
//! ([`SampleSet`]), so every bucket can reconstruct its own pixels from the samples
//! around them and buckets never write each other's pixels: the image does not
//! depend on which thread renders which bucket, or in which order.
//!
//! Samples carry their own time. The shutter is cut into `T` slices, the unit of
//! motion culling and of path resolution; a triangle whose corners move linearly
//! over a run of slices is one [`MovingTriangle`], and each sample tests it as it
//! is at the sample's own time (time-continuous visibility: no strobing). A
//! triangle that does not move is one [`TriangleSetup`] for every slice. Within a
//! pixel, sample positions are correlated multi-jittered (Kensler 2013) and sample
//! times are a stratified permutation of the shutter (a Latin hypercube in time
//! against the 2D strata), one sample per time stratum, stored in time order. Every
//! random number is a hash of (seed, pixel, sample index, dimension) ([`sampling`]).
//!
//! Coverage is decided in fixed point ([`SUBPIXEL_BITS`] bits below the pixel) with a
//! top-left fill rule ([`TriangleSetup`]), so a mesh that tiles the screen covers each
//! sample exactly once: no cracks, no double hits.
//!
//! ```
//! use glam::Vec3;
//! use streak_raster::TriangleSetup;
//! // A triangle at depth 2 covering the pixel centre (1.5, 1.5).
//! let tri = TriangleSetup::new([Vec3::new(0.0, 0.0, 2.0), Vec3::new(4.0, 0.0, 2.0), Vec3::new(0.0, 4.0, 2.0)]).unwrap();
//! let hit = tri.test(streak_raster::to_fixed(1.5), streak_raster::to_fixed(1.5)).unwrap();
//! assert!((hit.depth - 2.0).abs() < 1e-6);
//! ```

mod bucket;
mod film;
mod filter;
mod samples;
pub mod sampling;
mod setup;

pub use bucket::{Bucket, BucketGrid, Rect};
pub use film::{Film, Tile};
pub use filter::{Filter, FilterKind};
pub use samples::{Moving, SampleSet, Visibility};
pub use setup::{
    Hit, Hull, LANES, LinearVertex, MovingTriangle, SUBPIXEL_BITS, SUBPIXEL_SCALE, SweptBox, TriangleSetup, opaque_at,
    to_fixed,
};

/// How an aperture is fitted to an image of another aspect ratio: UsdRenderSettings'
/// `aspectRatioConformPolicy`, whose schema fallback is `expandAperture`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ConformPolicy {
    /// Grow the aperture in one direction until it has the image's aspect: the whole
    /// aperture is seen, and more.
    #[default]
    ExpandAperture,
    /// Shrink the aperture in one direction until it has the image's aspect: the image
    /// shows part of the aperture.
    CropAperture,
    /// Keep the aperture height; the width follows from the image's aspect.
    AdjustApertureWidth,
    /// Keep the aperture width; the height follows from the image's aspect.
    AdjustApertureHeight,
    /// Keep the aperture; the pixels take whatever aspect makes the image cover it
    /// exactly (an authored pixel aspect ratio is disregarded).
    AdjustPixelAspectRatio,
}

impl ConformPolicy {
    /// Every policy with its USD token.
    pub const TOKENS: [(Self, &'static str); 5] = [
        (Self::ExpandAperture, "expandAperture"),
        (Self::CropAperture, "cropAperture"),
        (Self::AdjustApertureWidth, "adjustApertureWidth"),
        (Self::AdjustApertureHeight, "adjustApertureHeight"),
        (Self::AdjustPixelAspectRatio, "adjustPixelAspectRatio"),
    ];

    /// The policy a USD token names (`expandAperture`, ...).
    #[must_use]
    pub fn from_token(token: &str) -> Option<Self> {
        Self::TOKENS.iter().find(|(_, t)| *t == token).map(|(p, _)| *p)
    }

    /// The USD token of this policy.
    #[must_use]
    pub fn token(self) -> &'static str {
        Self::TOKENS.iter().find(|(p, _)| *p == self).map_or("expandAperture", |(_, t)| t)
    }

    /// `[width, height]` of `aperture` conformed to an image whose displayed width over
    /// height is `image_aspect`, about the aperture's centre. `AdjustPixelAspectRatio`
    /// keeps the aperture (the pixels change instead).
    #[must_use]
    pub fn conform(self, aperture: [f32; 2], image_aspect: f32) -> [f32; 2] {
        let [w, h] = aperture;
        let wider = image_aspect > w / h;
        let fit_width = [h * image_aspect, h];
        let fit_height = [w, w / image_aspect];
        match self {
            Self::ExpandAperture => {
                if wider {
                    fit_width
                } else {
                    fit_height
                }
            }
            Self::CropAperture => {
                if wider {
                    fit_height
                } else {
                    fit_width
                }
            }
            Self::AdjustApertureWidth => fit_width,
            Self::AdjustApertureHeight => fit_height,
            Self::AdjustPixelAspectRatio => aperture,
        }
    }
}

/// Perspective or orthographic: UsdGeomCamera `projection`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProjectionMode {
    /// Camera x / depth maps linearly to raster x.
    #[default]
    Perspective,
    /// Camera x maps linearly to raster x at every depth.
    Orthographic,
}

/// A camera's lens and film back as UsdGeomCamera describes them, in plain numbers.
///
/// Focal length, apertures and aperture offsets share one unit (USD: tenths of a
/// scene unit, so millimetres for centimetre scenes). The film window is
/// `[-aperture / 2 + offset, aperture / 2 + offset]` on each axis; in perspective it
/// sits at distance `focal_length` in front of the eye, in orthographic it *is* the
/// view volume's cross-section (aperture units are tenths of a scene unit, so a
/// 20-unit aperture sees 2 scene units) and the focal length is not used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lens {
    pub focal_length: f32,
    pub horizontal_aperture: f32,
    pub vertical_aperture: f32,
    /// Moves the film window right (positive) in aperture units: the image shifts left.
    pub horizontal_offset: f32,
    /// Moves the film window up (positive) in aperture units: the image shifts down.
    pub vertical_offset: f32,
    pub projection: ProjectionMode,
    /// Near and far clipping distances along the view axis (scene units).
    pub clipping: [f32; 2],
}

/// Projection from camera space (looking down -Z, +Y up) to raster space (pixels, +Y
/// down), perspective or orthographic, with separate x and y scales (the pixel aspect
/// ratio) and an off-centre window (the aperture offsets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Raster position of the view axis (camera x = y = 0).
    center: glam::Vec2,
    /// Raster pixels per camera unit, in x and in y (perspective: per unit of
    /// camera coordinate / depth).
    scale: glam::Vec2,
    orthographic: bool,
    near: f32,
    far: f32,
}

/// A lens aperture unit in scene units: USD apertures are tenths of a scene unit.
const APERTURE_UNIT: f32 = 0.1;

impl Projection {
    /// A centred perspective projection fitting `horizontal_aperture` to the image
    /// width, with square pixels: `focal_length` and `horizontal_aperture` in one
    /// unit; `clipping` = near, far.
    #[must_use]
    pub fn new(width: u32, height: u32, focal_length: f32, horizontal_aperture: f32, clipping: [f32; 2]) -> Self {
        let scale = width as f32 * focal_length / horizontal_aperture;
        Self {
            center: glam::Vec2::new(0.5 * width as f32, 0.5 * height as f32),
            scale: glam::Vec2::splat(scale),
            orthographic: false,
            near: clipping[0].max(1e-6),
            far: clipping[1],
        }
    }

    /// The projection of `lens` onto a `width` x `height` image whose pixels are
    /// `pixel_aspect` times as wide as they are tall, the aperture conformed to the
    /// image by `conform` (UsdRenderSettings semantics: the image aspect is
    /// `width * pixel_aspect / height`; the aperture offsets stay where they are).
    ///
    /// `None` when the image is empty, a number is not finite, an aperture or the
    /// pixel aspect is not positive, the focal length of a perspective lens is not
    /// positive, or the clipping range is not `0 <= near < far`.
    #[must_use]
    pub fn from_lens(width: u32, height: u32, lens: &Lens, conform: ConformPolicy, pixel_aspect: f32) -> Option<Self> {
        let positive = |x: f32| x.is_finite() && x > 0.0;
        let [near, far] = lens.clipping;
        let orthographic = lens.projection == ProjectionMode::Orthographic;
        let ok = width > 0
            && height > 0
            && (orthographic || positive(lens.focal_length))
            && positive(lens.horizontal_aperture)
            && positive(lens.vertical_aperture)
            && lens.horizontal_offset.is_finite()
            && lens.vertical_offset.is_finite()
            && positive(pixel_aspect)
            && near.is_finite()
            && far.is_finite()
            && near >= 0.0
            && far > near;
        if !ok {
            return None;
        }
        let (w, h) = (width as f32, height as f32);
        let [aperture_w, aperture_h] =
            conform.conform([lens.horizontal_aperture, lens.vertical_aperture], w * pixel_aspect / h);
        // The conformed window spans the image: pixels per aperture unit.
        let per_unit = glam::Vec2::new(w / aperture_w, h / aperture_h);
        let scale = if orthographic { per_unit / APERTURE_UNIT } else { per_unit * lens.focal_length };
        // The window's centre sits `offset` aperture units from the view axis, so the
        // axis lands that far from the image centre the other way (raster y is down).
        let center =
            glam::Vec2::new(0.5 * w - lens.horizontal_offset * per_unit.x, 0.5 * h + lens.vertical_offset * per_unit.y);
        let scale_ok = scale.is_finite() && scale.min_element() > 0.0 && center.is_finite();
        scale_ok.then_some(Self { center, scale, orthographic, near: near.max(1e-6), far })
    }

    /// Whether depth leaves raster x and y alone (orthographic): interpolation across
    /// a triangle is then linear in raster space, with no 1 / depth weighting.
    #[must_use]
    pub fn is_orthographic(&self) -> bool {
        self.orthographic
    }

    /// Raster pixels per camera unit in x and y (perspective: at depth 1).
    #[must_use]
    pub fn scale(&self) -> glam::Vec2 {
        self.scale
    }

    /// Raster position of the view axis.
    #[must_use]
    pub fn center(&self) -> glam::Vec2 {
        self.center
    }

    /// Raster position and depth (distance along the view axis) of a camera-space
    /// point, or `None` in front of the near plane or behind the far plane.
    #[inline]
    #[must_use]
    pub fn project(&self, p_camera: glam::Vec3) -> Option<glam::Vec3> {
        let depth = -p_camera.z;
        if !(depth >= self.near && depth <= self.far) {
            return None;
        }
        Some(self.project_unchecked(p_camera))
    }

    /// Raster position and depth of a camera-space point known to lie in the depth
    /// range (e.g. on a clipping plane), without the range test.
    #[inline]
    #[must_use]
    pub fn project_unchecked(&self, p_camera: glam::Vec3) -> glam::Vec3 {
        let depth = -p_camera.z;
        let k = if self.orthographic { self.scale } else { self.scale / depth };
        glam::Vec3::new(self.center.x + p_camera.x * k.x, self.center.y - p_camera.y * k.y, depth)
    }

    /// The near and far clipping distances.
    #[must_use]
    pub fn depth_range(&self) -> [f32; 2] {
        [self.near, self.far]
    }

    /// The largest raster distance a camera-space displacement of unit length at
    /// `depth` can cover (the larger of the x and y scales; for orthographic
    /// projections the same at every depth): for converting pixel tolerances to
    /// camera units.
    #[must_use]
    pub fn pixels_per_unit(&self, depth: f32) -> f32 {
        let scale = self.scale.max_element();
        if self.orthographic { scale } else { scale / depth.max(self.near) }
    }
}

#[cfg(test)]
mod projection_tests {
    use super::*;
    use glam::{Vec2, Vec3};

    /// A 36 x 24 film back (3:2) behind a 50 mm lens, clipping 0.1 .. 1000.
    fn lens() -> Lens {
        Lens {
            focal_length: 50.0,
            horizontal_aperture: 36.0,
            vertical_aperture: 24.0,
            horizontal_offset: 0.0,
            vertical_offset: 0.0,
            projection: ProjectionMode::Perspective,
            clipping: [0.1, 1000.0],
        }
    }

    fn project(width: u32, height: u32, lens: &Lens, conform: ConformPolicy, pixel_aspect: f32, p: Vec3) -> Vec2 {
        let projection = Projection::from_lens(width, height, lens, conform, pixel_aspect).expect("a valid lens");
        projection.project(p).expect("in the depth range").truncate()
    }

    fn assert_near(found: Vec2, expected: Vec2) {
        assert!((found - expected).abs().max_element() < 1e-3, "found {found}, expected {expected}");
    }

    /// (1, 0.5, -10): x / depth = 0.1, y / depth = 0.05.
    const P: Vec3 = Vec3::new(1.0, 0.5, -10.0);

    #[test]
    fn every_policy_on_an_image_wider_than_the_back() {
        // 200 x 100 is 2:1, wider than the 3:2 back.
        let cases = [
            // Expand: the height stays 24, the width grows to 24 * 2 = 48.
            // x: 100 + 0.1 * 200 * 50 / 48 = 100 + 20.8333; y: 50 - 0.05 * 100 * 50 / 24 = 50 - 10.4167.
            (ConformPolicy::ExpandAperture, Vec2::new(120.8333, 39.5833)),
            // Crop: the width stays 36, the height shrinks to 36 / 2 = 18.
            // x: 100 + 0.1 * 200 * 50 / 36 = 100 + 27.7778; y: 50 - 0.05 * 100 * 50 / 18 = 50 - 13.8889.
            (ConformPolicy::CropAperture, Vec2::new(127.7778, 36.1111)),
            // Adjust width: 24 high, 48 wide (as expand here).
            (ConformPolicy::AdjustApertureWidth, Vec2::new(120.8333, 39.5833)),
            // Adjust height: 36 wide, 18 high (as crop here).
            (ConformPolicy::AdjustApertureHeight, Vec2::new(127.7778, 36.1111)),
            // Adjust pixel aspect: 36 x 24 kept, pixels 1.5 / 2 = 0.75 as wide as tall.
            // x: 100 + 0.1 * 200 * 50 / 36 = 127.7778; y: 50 - 0.05 * 100 * 50 / 24 = 39.5833.
            (ConformPolicy::AdjustPixelAspectRatio, Vec2::new(127.7778, 39.5833)),
        ];
        for (policy, expected) in cases {
            assert_near(project(200, 100, &lens(), policy, 1.0, P), expected);
        }
    }

    #[test]
    fn every_policy_on_an_image_narrower_than_the_back() {
        // 100 x 100 is 1:1, narrower than the 3:2 back.
        let cases = [
            // Expand: the width stays 36, the height grows to 36.
            // x: 50 + 0.1 * 100 * 50 / 36 = 50 + 13.8889; y: 50 - 0.05 * 100 * 50 / 36 = 50 - 6.9444.
            (ConformPolicy::ExpandAperture, Vec2::new(63.8889, 43.0556)),
            // Crop: the height stays 24, the width shrinks to 24.
            // x: 50 + 0.1 * 100 * 50 / 24 = 50 + 20.8333; y: 50 - 0.05 * 100 * 50 / 24 = 50 - 10.4167.
            (ConformPolicy::CropAperture, Vec2::new(70.8333, 39.5833)),
            // Adjust width: 24 x 24 (as crop here).
            (ConformPolicy::AdjustApertureWidth, Vec2::new(70.8333, 39.5833)),
            // Adjust height: 36 x 36 (as expand here).
            (ConformPolicy::AdjustApertureHeight, Vec2::new(63.8889, 43.0556)),
            // Adjust pixel aspect: 36 x 24 kept.
            // x: 50 + 0.1 * 100 * 50 / 36 = 63.8889; y: 50 - 0.05 * 100 * 50 / 24 = 39.5833.
            (ConformPolicy::AdjustPixelAspectRatio, Vec2::new(63.8889, 39.5833)),
        ];
        for (policy, expected) in cases {
            assert_near(project(100, 100, &lens(), policy, 1.0, P), expected);
        }
    }

    #[test]
    fn pixel_aspect_ratio_widens_the_image() {
        // 100 x 100 pixels twice as wide as tall show a 2:1 picture: expand keeps the
        // height 24 and widens the back to 48.
        // x: 50 + 0.1 * 100 * 50 / 48 = 50 + 10.4167; y: 50 - 0.05 * 100 * 50 / 24 = 50 - 10.4167.
        assert_near(project(100, 100, &lens(), ConformPolicy::ExpandAperture, 2.0, P), Vec2::new(60.4167, 39.5833));
        // adjustPixelAspectRatio disregards the authored pixel aspect.
        assert_eq!(
            project(100, 100, &lens(), ConformPolicy::AdjustPixelAspectRatio, 2.0, P),
            project(100, 100, &lens(), ConformPolicy::AdjustPixelAspectRatio, 1.0, P)
        );
    }

    #[test]
    fn aperture_offsets_shift_the_image() {
        // 300 x 200 has the back's 3:2 aspect: 300 / 36 px per mm across, 200 / 24 down.
        // A window moved right by 3.6 mm and up by 2.4 mm shows the view axis
        // 3.6 * 300 / 36 = 30 px left of and 2.4 * 200 / 24 = 20 px below the centre.
        let shifted = Lens { horizontal_offset: 3.6, vertical_offset: 2.4, ..lens() };
        let axis = Vec3::new(0.0, 0.0, -5.0);
        assert_near(project(300, 200, &shifted, ConformPolicy::ExpandAperture, 1.0, axis), Vec2::new(120.0, 120.0));
        // Every point moves by the same pixels.
        let plain = project(300, 200, &lens(), ConformPolicy::ExpandAperture, 1.0, P);
        let moved = project(300, 200, &shifted, ConformPolicy::ExpandAperture, 1.0, P);
        assert_near(moved - plain, Vec2::new(-30.0, 20.0));
        // Conforming keeps the offset window's centre: expanding the 36 x 24 back to
        // 2:1 at 200 x 100 makes it 48 x 24, so 3.6 mm are 3.6 * 200 / 48 = 15 px.
        let wide = project(200, 100, &shifted, ConformPolicy::ExpandAperture, 1.0, axis);
        assert_near(wide, Vec2::new(100.0 - 15.0, 50.0 + 2.4 * 100.0 / 24.0));
    }

    #[test]
    fn orthographic_maps_x_linearly_at_every_depth() {
        // A 20 x 10 aperture is 2 x 1 scene units; at 200 x 100 that is 100 px per unit.
        let ortho = Lens {
            horizontal_aperture: 20.0,
            vertical_aperture: 10.0,
            projection: ProjectionMode::Orthographic,
            ..lens()
        };
        let projection = Projection::from_lens(200, 100, &ortho, ConformPolicy::ExpandAperture, 1.0).expect("valid");
        assert!(projection.is_orthographic());
        for depth in [0.5, 1.0, 10.0, 999.0] {
            for (x, raster_x) in [(-1.0, 0.0), (-0.25, 75.0), (0.0, 100.0), (0.5, 150.0), (1.0, 200.0)] {
                let p = projection.project(Vec3::new(x, 0.5, -depth)).expect("in range");
                // y = 0.5 is the top edge: 50 - 0.5 * 100 = 0.
                assert_near(p.truncate(), Vec2::new(raster_x, 0.0));
                assert_eq!(p.z, depth);
            }
            assert_eq!(projection.pixels_per_unit(depth), 100.0);
        }
        // The focal length plays no part.
        let other = Lens { focal_length: 0.0, ..ortho };
        assert_eq!(Projection::from_lens(200, 100, &other, ConformPolicy::ExpandAperture, 1.0), Some(projection));
    }

    #[test]
    fn a_four_by_three_back_at_1920x1080_is_seen_whole_with_expand() {
        // 20.955 x 15.71625 is 4:3. At 16:9 expand keeps the height and widens the back
        // to 15.71625 * 16 / 9 = 27.94, so the 4:3 aperture spans
        // 1920 * 20.955 / 27.94 = 1440 px: columns 240 .. 1680, and every row.
        let back = Lens { focal_length: 35.0, horizontal_aperture: 20.955, vertical_aperture: 15.71625, ..lens() };
        let projection = Projection::from_lens(1920, 1080, &back, ConformPolicy::ExpandAperture, 1.0).expect("valid");
        let depth = 7.0;
        let half = Vec2::new(back.horizontal_aperture, back.vertical_aperture) * 0.5 / back.focal_length * depth;
        for (sx, sy, expected) in [
            (-1.0, 1.0, Vec2::new(240.0, 0.0)),
            (1.0, 1.0, Vec2::new(1680.0, 0.0)),
            (-1.0, -1.0, Vec2::new(240.0, 1080.0)),
            (1.0, -1.0, Vec2::new(1680.0, 1080.0)),
        ] {
            let corner = projection.project(Vec3::new(sx * half.x, sy * half.y, -depth)).expect("in range");
            assert!((corner.truncate() - expected).abs().max_element() < 0.05, "{corner} vs {expected}");
            // Inside the image, up to f32 rounding of the edge rows.
            let slack = 0.01;
            assert!((-slack..=1920.0 + slack).contains(&corner.x) && (-slack..=1080.0 + slack).contains(&corner.y));
        }
        // The old fit (horizontal aperture to the width) crops the top and bottom.
        let old = Projection::new(1920, 1080, 35.0, 20.955, [0.1, 1000.0]);
        let top = old.project(Vec3::new(0.0, half.y, -depth)).expect("in range");
        assert!(top.y < -100.0, "{top}");
    }

    #[test]
    fn new_is_a_centred_square_pixel_lens() {
        let old = Projection::new(200, 100, 50.0, 36.0, [0.1, 1000.0]);
        // The same back with the image's aspect (vertical aperture 18) and no offsets.
        let lens = Lens { vertical_aperture: 18.0, ..lens() };
        let conformed = Projection::from_lens(200, 100, &lens, ConformPolicy::CropAperture, 1.0).expect("valid");
        let (a, b) = (old.project(P).expect("in"), conformed.project(P).expect("in"));
        assert!((a - b).abs().max_element() < 1e-4, "{a} vs {b}");
        assert_eq!(old.pixels_per_unit(10.0), 200.0 * 50.0 / 36.0 / 10.0);
    }

    #[test]
    fn unusable_lenses_are_refused() {
        let bad = [
            Lens { focal_length: 0.0, ..lens() },
            Lens { horizontal_aperture: -1.0, ..lens() },
            Lens { vertical_aperture: f32::NAN, ..lens() },
            Lens { horizontal_offset: f32::INFINITY, ..lens() },
            Lens { clipping: [10.0, 1.0], ..lens() },
        ];
        for l in bad {
            assert!(Projection::from_lens(100, 100, &l, ConformPolicy::ExpandAperture, 1.0).is_none(), "{l:?}");
        }
        assert!(Projection::from_lens(100, 100, &lens(), ConformPolicy::ExpandAperture, 0.0).is_none());
        assert!(Projection::from_lens(0, 100, &lens(), ConformPolicy::ExpandAperture, 1.0).is_none());
    }

    #[test]
    fn policies_round_trip_their_tokens() {
        for (policy, token) in ConformPolicy::TOKENS {
            assert_eq!(ConformPolicy::from_token(token), Some(policy));
            assert_eq!(policy.token(), token);
        }
        assert_eq!(ConformPolicy::default(), ConformPolicy::ExpandAperture);
        assert_eq!(ConformPolicy::from_token("fit"), None);
    }
}
