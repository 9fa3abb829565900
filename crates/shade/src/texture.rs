//! Images for lighting: a linear RGB raster, and the latitude-longitude environment
//! of a `DomeLight` with the distribution to importance-sample it.
//!
//! The lat-long layout is OpenEXR's, which UsdLux's `DomeLight` adopts: pixel `x`
//! is longitude from `+pi` (left) to `-pi` (right), pixel `y` latitude from `+pi/2`
//! (top) to `-pi/2`; latitude `+pi/2` is `+Y`, longitude 0 is `+Z` and longitude
//! `pi/2` is `+X`.

use glam::Vec3;
use std::f32::consts::PI;

/// A linear RGB raster, row by row from the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<Vec3>,
}

impl Image {
    /// `None` unless `texels` holds `width * height` values and neither is 0.
    #[must_use]
    pub fn new(width: u32, height: u32, texels: Vec<Vec3>) -> Option<Self> {
        (width > 0 && height > 0 && texels.len() == width as usize * height as usize).then_some(Self {
            width,
            height,
            texels,
        })
    }

    /// The texel at column `x`, row `y` (clamped into the image).
    #[must_use]
    pub fn texel(&self, x: i64, y: i64) -> Vec3 {
        let x = x.clamp(0, i64::from(self.width) - 1) as usize;
        let y = y.clamp(0, i64::from(self.height) - 1) as usize;
        self.texels[y * self.width as usize + x]
    }
}

/// The image on a `RectLight`'s face (UsdLux `texture:file`), with its mean (the
/// whole face seen as one direction).
#[derive(Debug, Clone, PartialEq)]
pub struct RectMap {
    image: Image,
    mean: Vec3,
}

impl RectMap {
    #[must_use]
    pub fn new(image: Image) -> Self {
        let sum: Vec3 = image.texels.iter().copied().sum();
        let mean = sum / image.texels.len().max(1) as f32;
        Self { image, mean }
    }

    #[must_use]
    pub fn image(&self) -> &Image {
        &self.image
    }

    /// The mean of the texels (each covers the same area of the face).
    #[must_use]
    pub fn mean(&self) -> Vec3 {
        self.mean
    }

    /// The texel (nearest) at `(x, y)` of the face, both in `[-1, 1]` along the
    /// light's X and Y: the image's top-left corner at `(+1, +1)`, its bottom-right
    /// at `(-1, -1)` (UsdLuxRectLight: "a texture file's min coordinates should be at
    /// (+X, +Y) and max coordinates at (-X, -Y)").
    #[must_use]
    pub fn eval(&self, x: f32, y: f32) -> Vec3 {
        let (w, h) = (self.image.width as f32, self.image.height as f32);
        let column = ((1.0 - x) * 0.5 * w).floor();
        let row = ((1.0 - y) * 0.5 * h).floor();
        // Clamped into the image (`texel` clamps; NaN becomes column 0).
        self.image.texel(column as i64, row as i64)
    }
}

/// A `DomeLight`'s lat-long environment, importance-sampled by texel power.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    image: Image,
    /// Cumulative weights of the rows (`height + 1` values from 0 to 1).
    rows: Vec<f32>,
    /// Per row, cumulative weights of its texels (`width + 1` values from 0 to 1).
    columns: Vec<f32>,
    /// Per row, its weight (for densities).
    row_weight: Vec<f32>,
    /// Per texel, its share of its row.
    texel_weight: Vec<f32>,
}

impl Environment {
    /// The environment of `image`, its texels weighted by luminance times the solid
    /// angle of their row (a texel near a pole covers less of the sphere).
    #[must_use]
    pub fn new(image: Image) -> Self {
        let (w, h) = (image.width as usize, image.height as usize);
        let mut rows = vec![0.0f32; h + 1];
        let mut columns = vec![0.0f32; h * (w + 1)];
        let mut row_weight = vec![0.0f32; h];
        let mut texel_weight = vec![0.0f32; w * h];
        let luminance = |c: Vec3| (0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z).max(0.0);
        for y in 0..h {
            let sin = (PI * (y as f32 + 0.5) / h as f32).sin();
            // A floor so that no direction has zero density (dark texels still light).
            let row: Vec<f32> = (0..w).map(|x| (luminance(image.texels[y * w + x]) + 1e-6) * sin).collect();
            let total: f32 = row.iter().sum();
            let c = &mut columns[y * (w + 1)..(y + 1) * (w + 1)];
            let mut acc = 0.0;
            for (x, v) in row.iter().enumerate() {
                acc += v;
                c[x + 1] = acc / total;
                texel_weight[y * w + x] = v / total;
            }
            row_weight[y] = total;
        }
        let all: f32 = row_weight.iter().sum();
        let mut acc = 0.0;
        for y in 0..h {
            acc += row_weight[y];
            rows[y + 1] = acc / all;
            row_weight[y] /= all;
        }
        Self { image, rows, columns, row_weight, texel_weight }
    }

    #[must_use]
    pub fn image(&self) -> &Image {
        &self.image
    }

    /// The mean radiance over the sphere (texels weighted by their solid angle).
    #[must_use]
    pub fn mean(&self) -> Vec3 {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let mut sum = Vec3::ZERO;
        let mut weight = 0.0;
        for y in 0..h {
            let sin = (PI * (y as f32 + 0.5) / h as f32).sin();
            for x in 0..w {
                sum += self.image.texels[y * w + x] * sin;
                weight += sin;
            }
        }
        if weight > 0.0 { sum / weight } else { Vec3::ZERO }
    }

    /// The texel (nearest) seen in unit direction `d` (in the dome's own space).
    #[must_use]
    pub fn eval(&self, d: Vec3) -> Vec3 {
        let (x, y) = self.pixel(d);
        self.image.texel(x as i64, y as i64)
    }

    /// Continuous pixel coordinates of direction `d`.
    fn pixel(&self, d: Vec3) -> (f32, f32) {
        let lon = d.x.atan2(d.z);
        let lat = d.y.clamp(-1.0, 1.0).asin();
        let x = (PI - lon) / (2.0 * PI) * self.image.width as f32;
        let y = (0.5 * PI - lat) / PI * self.image.height as f32;
        (x.clamp(0.0, self.image.width as f32 - 1e-3), y.clamp(0.0, self.image.height as f32 - 1e-3))
    }

    fn direction(&self, x: f32, y: f32) -> Vec3 {
        let lon = PI - 2.0 * PI * x / self.image.width as f32;
        let lat = 0.5 * PI - PI * y / self.image.height as f32;
        Vec3::new(lat.cos() * lon.sin(), lat.sin(), lat.cos() * lon.cos())
    }

    /// A direction (in the dome's own space) drawn from `u` in `[0, 1)^2` with
    /// density proportional to the texels' power, its radiance and its density per
    /// unit solid angle.
    #[must_use]
    pub fn sample(&self, u: [f32; 2]) -> (Vec3, Vec3, f32) {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let y = find(&self.rows, u[0]).min(h - 1);
        let fy = (u[0] - self.rows[y]) / (self.rows[y + 1] - self.rows[y]).max(1e-30);
        let c = &self.columns[y * (w + 1)..(y + 1) * (w + 1)];
        let x = find(c, u[1]).min(w - 1);
        let fx = (u[1] - c[x]) / (c[x + 1] - c[x]).max(1e-30);
        let d = self.direction(x as f32 + fx.clamp(0.0, 1.0), y as f32 + fy.clamp(0.0, 1.0));
        let radiance = self.image.texel(x as i64, y as i64);
        (d, radiance, self.density(x, y, d))
    }

    /// The density per unit solid angle of drawing direction `d` (own space).
    #[must_use]
    pub fn pdf(&self, d: Vec3) -> f32 {
        let (x, y) = self.pixel(d);
        self.density(x as usize, y as usize, d)
    }

    fn density(&self, x: usize, y: usize, d: Vec3) -> f32 {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let (x, y) = (x.min(w - 1), y.min(h - 1));
        // Per unit of image area (the unit square), then per solid angle: the square
        // maps onto the sphere with Jacobian 2 pi^2 cos(latitude).
        let per_area = self.row_weight[y] * self.texel_weight[y * w + x] * (w * h) as f32;
        let cos_lat = (1.0 - d.y * d.y).max(0.0).sqrt();
        per_area / (2.0 * PI * PI * cos_lat).max(1e-12)
    }
}

/// The interval `k` of cumulative `cdf` (increasing, from 0 to 1) holding `u`.
fn find(cdf: &[f32], u: f32) -> usize {
    cdf.partition_point(|&c| c <= u).saturating_sub(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_is_openexrs() {
        let env = Environment::new(Image::new(8, 4, vec![Vec3::ONE; 32]).expect("an image"));
        // Centre of the image: latitude 0, longitude 0: +Z.
        assert!((env.direction(4.0, 2.0) - Vec3::Z).length() < 1e-5);
        // A quarter from the left: longitude pi/2: +X. Top: +Y.
        assert!((env.direction(2.0, 2.0) - Vec3::X).length() < 1e-5);
        assert!((env.direction(4.0, 0.0) - Vec3::Y).length() < 1e-5);
        for d in [Vec3::X, Vec3::Z, Vec3::new(0.3, 0.5, -0.8).normalize()] {
            let (x, y) = env.pixel(d);
            assert!((env.direction(x, y) - d).length() < 1e-4, "{d}");
        }
    }

    #[test]
    fn sampling_follows_the_power_and_its_density_integrates_to_one() {
        // One bright texel among dim ones: most samples land in it, and the
        // estimate of the total power (radiance over density) is right.
        let (w, h) = (16u32, 8u32);
        let mut texels = vec![Vec3::splat(0.1); (w * h) as usize];
        texels[(3 * w + 5) as usize] = Vec3::splat(100.0);
        let env = Environment::new(Image::new(w, h, texels.clone()).expect("an image"));
        let n = 200;
        let (mut bright, mut estimate) = (0, 0.0f64);
        for i in 0..n * n {
            let u = [((i % n) as f32 + 0.5) / n as f32, ((i / n) as f32 + 0.5) / n as f32];
            let (d, radiance, pdf) = env.sample(u);
            assert!((d.length() - 1.0).abs() < 1e-4 && pdf > 0.0);
            assert!((env.pdf(d) / pdf - 1.0).abs() < 1e-3, "pdf of the sampled direction");
            if radiance.x > 50.0 {
                bright += 1;
            }
            estimate += f64::from(radiance.x / pdf);
        }
        let estimate = estimate / f64::from(n * n);
        // The exact integral of radiance over the sphere: each texel's value times
        // its solid angle (2 pi / w) (cos lat0 - cos lat1 ... in latitude bands).
        let exact: f64 = (0..h)
            .map(|y| {
                let band = |yy: f64| (std::f64::consts::PI * yy / f64::from(h)).cos();
                let solid = 2.0 * std::f64::consts::PI / f64::from(w) * (band(f64::from(y)) - band(f64::from(y + 1)));
                (0..w).map(|x| f64::from(texels[(y * w + x) as usize].x)).sum::<f64>() * solid
            })
            .sum();
        assert!((estimate / exact - 1.0).abs() < 0.02, "{estimate} vs {exact}");
        assert!(bright > (n * n) as usize / 2, "{bright} of {} samples in the bright texel", n * n);
    }
}

/// What a texture lookup outside `[0, 1]` finds (UsdUVTexture `wrapS` / `wrapT`;
/// `useMetadata` with no metadata in the file is `Black`, as the spec says).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Wrap {
    #[default]
    Black,
    Clamp,
    Repeat,
    Mirror,
}

/// One mip level: RGBA texels, row by row from the top.
#[derive(Debug, Clone, PartialEq)]
struct Level {
    width: u32,
    height: u32,
    texels: Vec<glam::Vec4>,
}

/// A mip-mapped RGBA texture for UsdUVTexture, looked up at `st` (origin at the
/// image's lower left, as USD's texture coordinates are) with a footprint.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    levels: Vec<Level>,
    pub wrap: [Wrap; 2],
}

impl Texture {
    /// The texture of `texels` (`width * height`, row by row from the top) with its
    /// mip chain (each level the 2x2 box average of the one above, down to 1x1).
    /// `None` for an empty or inconsistent image.
    #[must_use]
    pub fn new(width: u32, height: u32, texels: Vec<glam::Vec4>, wrap: [Wrap; 2]) -> Option<Self> {
        if width == 0 || height == 0 || texels.len() != width as usize * height as usize {
            return None;
        }
        let mut levels = vec![Level { width, height, texels }];
        while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let (w, h) = (last.width.div_ceil(2), last.height.div_ceil(2));
            let mut next = Vec::with_capacity(w as usize * h as usize);
            for y in 0..h {
                for x in 0..w {
                    let at = |dx: u32, dy: u32| {
                        let (sx, sy) = ((2 * x + dx).min(last.width - 1), (2 * y + dy).min(last.height - 1));
                        last.texels[(sy * last.width + sx) as usize]
                    };
                    next.push((at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1)) * 0.25);
                }
            }
            levels.push(Level { width: w, height: h, texels: next });
        }
        Some(Self { levels, wrap })
    }

    /// Width and height of the full-resolution level.
    #[must_use]
    pub fn size(&self) -> [u32; 2] {
        [self.levels[0].width, self.levels[0].height]
    }

    /// Trilinear lookup: `st` in texture space, `footprint` the width in `st` of the
    /// area the lookup stands for (the renderer passes the longer of a pixel's, or
    /// an undersampled node's, screen-space extents on the surface, the width over
    /// the cosine of the view's slant, times the triangle's isotropic `st` per
    /// world unit); 0 for the finest level.
    #[must_use]
    pub fn sample(&self, st: glam::Vec2, footprint: f32) -> glam::Vec4 {
        let [w, h] = self.size();
        let texels = footprint.max(0.0) * w.max(h) as f32;
        let lambda = if texels > 1.0 { texels.log2() } else { 0.0 };
        let top = (self.levels.len() - 1) as f32;
        let lambda = lambda.clamp(0.0, top);
        let k = lambda.floor() as usize;
        let f = lambda - k as f32;
        let a = self.bilinear(k, st);
        if f > 0.0 && k + 1 < self.levels.len() { a.lerp(self.bilinear(k + 1, st), f) } else { a }
    }

    fn bilinear(&self, k: usize, st: glam::Vec2) -> glam::Vec4 {
        let level = &self.levels[k];
        let x = st.x * level.width as f32 - 0.5;
        // t = 0 is the bottom row.
        let y = (1.0 - st.y) * level.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |xi: i64, yi: i64| self.texel(level, xi, yi);
        let (xi, yi) = (x0 as i64, y0 as i64);
        let top = texel(xi, yi).lerp(texel(xi + 1, yi), fx);
        let bottom = texel(xi, yi + 1).lerp(texel(xi + 1, yi + 1), fx);
        top.lerp(bottom, fy)
    }

    fn texel(&self, level: &Level, x: i64, y: i64) -> glam::Vec4 {
        let wrap = |i: i64, n: u32, mode: Wrap| -> Option<i64> {
            let n = i64::from(n);
            match mode {
                Wrap::Black => (0..n).contains(&i).then_some(i),
                Wrap::Clamp => Some(i.clamp(0, n - 1)),
                Wrap::Repeat => Some(i.rem_euclid(n)),
                Wrap::Mirror => {
                    let m = i.rem_euclid(2 * n);
                    Some(if m < n { m } else { 2 * n - 1 - m })
                }
            }
        };
        match (wrap(x, level.width, self.wrap[0]), wrap(y, level.height, self.wrap[1])) {
            (Some(x), Some(y)) => level.texels[(y * i64::from(level.width) + x) as usize],
            _ => glam::Vec4::ZERO,
        }
    }
}

/// UsdTransform2d: `st` scaled, then rotated by `rotation` degrees
/// (counter-clockwise), then translated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform2d {
    pub scale: glam::Vec2,
    pub rotation: f32,
    pub translation: glam::Vec2,
}

impl Default for Transform2d {
    fn default() -> Self {
        Self { scale: glam::Vec2::ONE, rotation: 0.0, translation: glam::Vec2::ZERO }
    }
}

impl Transform2d {
    #[must_use]
    pub fn apply(&self, st: glam::Vec2) -> glam::Vec2 {
        let p = st * self.scale;
        let (s, c) = self.rotation.to_radians().sin_cos();
        glam::Vec2::new(c * p.x - s * p.y, s * p.x + c * p.y) + self.translation
    }
}

#[cfg(test)]
mod texture_tests {
    use super::*;
    use glam::{Vec2, Vec4};

    /// An `n` x `n` checker, white in the image's top-left texel.
    fn checker(n: u32, wrap: Wrap) -> Texture {
        let texels = (0..n * n)
            .map(|i| if (i % n + i / n).is_multiple_of(2) { Vec4::ONE } else { Vec4::new(0.0, 0.0, 0.0, 1.0) })
            .collect();
        Texture::new(n, n, texels, [wrap; 2]).expect("a texture")
    }

    #[test]
    fn st_puts_the_origin_at_the_lower_left() {
        let t = checker(4, Wrap::Clamp);
        // Texel centres: (0.125, 0.875) is the top-left texel (white), (0.125, 0.625)
        // the one below it (black), (0.125, 0.125) the bottom-left (black: 4 rows).
        assert_eq!(t.sample(Vec2::new(0.125, 0.875), 0.0), Vec4::ONE);
        assert_eq!(t.sample(Vec2::new(0.125, 0.625), 0.0).x, 0.0);
        assert_eq!(t.sample(Vec2::new(0.125, 0.125), 0.0).x, 0.0);
        assert_eq!(t.sample(Vec2::new(0.375, 0.125), 0.0).x, 1.0);
    }

    #[test]
    fn wrap_modes() {
        let at = |wrap, s: f32| checker(4, wrap).sample(Vec2::new(s, 0.875), 0.0).x;
        // One texel beyond the right edge (s = 1.125): texel column 4.
        assert_eq!(at(Wrap::Black, 1.125), 0.0);
        assert_eq!(checker(4, Wrap::Black).sample(Vec2::new(1.125, 0.875), 0.0).w, 0.0, "black is transparent");
        assert_eq!(at(Wrap::Clamp, 1.125), at(Wrap::Clamp, 0.875));
        assert_eq!(at(Wrap::Repeat, 1.125), at(Wrap::Repeat, 0.125));
        assert_eq!(at(Wrap::Mirror, 1.125), at(Wrap::Mirror, 0.875));
        assert_eq!(at(Wrap::Mirror, -0.125), at(Wrap::Mirror, 0.125));
    }

    #[test]
    fn a_wide_footprint_averages_the_checker() {
        let t = checker(64, Wrap::Repeat);
        // A texel's centre.
        let st = Vec2::new(37.5 / 64.0, 20.5 / 64.0);
        assert!((t.sample(st, 0.0).x - 0.5).abs() > 0.49, "finest level: a texel");
        assert!((t.sample(st, 0.5).x - 0.5).abs() < 1e-3, "a footprint of half the texture");
        // In between, trilinear blending moves smoothly towards grey.
        let c = |f: f32| (t.sample(st, f).x - 0.5).abs();
        assert!(c(1.0 / 64.0) >= c(4.0 / 64.0) && c(4.0 / 64.0) >= c(16.0 / 64.0));
    }

    #[test]
    fn transform2d_scales_rotates_then_translates() {
        let t = Transform2d { scale: Vec2::new(2.0, 1.0), rotation: 90.0, translation: Vec2::new(0.5, 0.0) };
        let p = t.apply(Vec2::new(1.0, 0.0));
        assert!((p - Vec2::new(0.5, 2.0)).length() < 1e-5, "{p}");
        assert_eq!(Transform2d::default().apply(Vec2::new(0.3, 0.4)), Vec2::new(0.3, 0.4));
    }
}
