//! The fold metrics: IoU between the upper half and the bottom half, projected onto the table.
//!
//! Both are pure functions of two point sets (x and y are read; z is ignored).

/// Cell size of [`fold_iou`], in metres (the reference code's 1 cm).
pub const FOLD_IOU_CELL: f32 = 0.01;

/// The headline metric, the reference definition: occupancy IoU of the upper points against the
/// bottom reference points on a grid of `cell` metres over their joint bounding box (a cell is
/// occupied if any point falls in it).
///
/// Unlike the reference code, a point on the far edge of the box (a span that is an exact
/// multiple of the cell) lands in the last cell instead of overflowing the grid.
pub fn fold_iou(upper: &[[f32; 3]], bottom: &[[f32; 3]], cell: f32) -> f32 {
    if upper.is_empty() || bottom.is_empty() {
        return 0.0;
    }
    let mut grid = OccupancyGrid::over(upper, bottom, cell);
    // Bounded so a stray point cannot allocate a huge grid.
    grid.dims = grid.dims.map(|n| n.min(1 << 14));
    grid.iou(upper, bottom)
}

/// A point that has a position in the table plane (its x and y).
pub(crate) trait Planar: Copy {
    /// x and y.
    fn xy(self) -> [f32; 2];
}

impl Planar for [f32; 2] {
    #[inline]
    fn xy(self) -> [f32; 2] {
        self
    }
}

impl Planar for [f32; 3] {
    #[inline]
    fn xy(self) -> [f32; 2] {
        [self[0], self[1]]
    }
}

/// The one occupancy-IoU kernel, shared by the ground-truth metric and the cameras' estimate:
/// cells of `cell` metres from `lo`, `dims` per axis; cell `i` covers
/// `[lo + i*cell, lo + (i+1)*cell)` and indices are clamped into the grid.
pub(crate) struct OccupancyGrid {
    /// Lower corner of the grid (metres).
    pub lo: [f32; 2],
    /// Cells per axis.
    pub dims: [usize; 2],
    /// Cell side (metres).
    pub cell: f32,
}

impl OccupancyGrid {
    /// The grid over the joint bounding box of `a` and `b`: `floor(span/cell) + 1` cells per
    /// axis, so a point on the far edge (a span that is an exact multiple of the cell) lands in
    /// the last cell.
    pub fn over<P: Planar>(a: &[P], b: &[P], cell: f32) -> Self {
        let (lo, hi) = joint_bounds(a, b);
        Self { lo, dims: [grid_cells(lo[0], hi[0], cell), grid_cells(lo[1], hi[1], cell)], cell }
    }

    /// IoU of the cells occupied by `upper` and by `bottom` (0 when neither occupies any).
    pub fn iou<P: Planar>(&self, upper: &[P], bottom: &[P]) -> f32 {
        let (lo, dims, cell) = (self.lo, self.dims, self.cell);
        let mut occupied = vec![0u8; dims[0] * dims[1]];
        let index = |p: [f32; 2]| {
            let ix = (((p[0] - lo[0]) / cell) as usize).min(dims[0] - 1);
            let iy = (((p[1] - lo[1]) / cell) as usize).min(dims[1] - 1);
            iy * dims[0] + ix
        };
        for p in upper {
            occupied[index(p.xy())] |= 1;
        }
        for p in bottom {
            occupied[index(p.xy())] |= 2;
        }
        ratio(&occupied)
    }
}

/// The area-based variant: each point stands for a disc of `radius` metres, the discs are
/// rasterised on a grid of `cell` metres, and the IoU is that of the two covered areas. It
/// measures covered area rather than lattice alignment: with `radius` ≈ 0.71 × the particle
/// spacing the discs of a lattice leave no gaps.
pub fn fold_iou_area(upper: &[[f32; 3]], bottom: &[[f32; 3]], radius: f32, cell: f32) -> f32 {
    if upper.is_empty() || bottom.is_empty() {
        return 0.0;
    }
    let (mut lo, mut hi) = joint_bounds(upper, bottom);
    for k in 0..2 {
        lo[k] -= radius;
        hi[k] += radius;
    }
    let dims = [grid_cells(lo[0], hi[0], cell).min(1 << 14), grid_cells(lo[1], hi[1], cell).min(1 << 14)];
    let mut covered = vec![0u8; dims[0] * dims[1]];
    let r2 = radius * radius;
    let mut paint = |points: &[[f32; 3]], bit: u8| {
        for p in points {
            let (x0, x1) = cell_range(p[0] - radius, p[0] + radius, lo[0], cell, dims[0]);
            let (y0, y1) = cell_range(p[1] - radius, p[1] + radius, lo[1], cell, dims[1]);
            for iy in y0..=y1 {
                let cy = lo[1] + (iy as f32 + 0.5) * cell - p[1];
                for ix in x0..=x1 {
                    let cx = lo[0] + (ix as f32 + 0.5) * cell - p[0];
                    if cx * cx + cy * cy <= r2 {
                        covered[iy * dims[0] + ix] |= bit;
                    }
                }
            }
        }
    };
    paint(upper, 1);
    paint(bottom, 2);
    ratio(&covered)
}

fn joint_bounds<P: Planar>(a: &[P], b: &[P]) -> ([f32; 2], [f32; 2]) {
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for p in a.iter().chain(b) {
        let p = p.xy();
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Cells of size `cell` covering [lo, hi] (at least one).
fn grid_cells(lo: f32, hi: f32, cell: f32) -> usize {
    (((hi - lo) / cell).floor() as usize).saturating_add(1)
}

fn cell_range(a: f32, b: f32, lo: f32, cell: f32, n: usize) -> (usize, usize) {
    let i0 = ((a - lo) / cell).floor().max(0.0) as usize;
    let i1 = ((b - lo) / cell).floor().max(0.0) as usize;
    (i0.min(n - 1), i1.min(n - 1))
}

fn ratio(bits: &[u8]) -> f32 {
    let (mut both, mut any) = (0u32, 0u32);
    for b in bits {
        both += (*b == 3) as u32;
        any += (*b != 0) as u32;
    }
    if any == 0 {
        0.0
    } else {
        both as f32 / any as f32
    }
}
