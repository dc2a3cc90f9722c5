//! The one palette of HalfFold's pictures: the cameras' RGB images, the camera modes' compositor
//! (`render_mode = "rgb_array"` with a perceiver) and the top/side picture of the particle
//! modes ([`crate::render_particles`]). The same thing has the same colour in all of them.

/// Colours, RGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Palette {
    /// The upper half, the one being folded (orange).
    pub upper: [u8; 3],
    /// The bottom half (blue).
    pub bottom: [u8; 3],
    /// Cloud points without a label (grey).
    pub unlabelled: [u8; 3],
    /// The gripper (dark grey): the cameras' sphere and the Python view's cross.
    pub gripper: [u8; 3],
    /// Where the fold goes (green): the place ring of the Python view and the fold segment of the
    /// compositor's cloud panel.
    pub target: [u8; 3],
    /// The outline fitted at t = 0 (near-white), in the cloud panel.
    pub outline: [u8; 3],
    /// The table as the cameras see it (grey).
    pub table: [u8; 3],
    /// What the cameras see beyond the table (near-black).
    pub background: [u8; 3],
    /// The background of the compositor's cloud panel (dark slate).
    pub panel: [u8; 3],
    /// The background of the particle modes' picture (off-white paper).
    pub paper: [u8; 3],
    /// Lines and labels on the paper (grey).
    pub rule: [u8; 3],
}

/// HalfFold's palette.
pub const PALETTE: Palette = Palette {
    upper: [220, 90, 60],
    bottom: [60, 125, 210],
    unlabelled: [170, 170, 170],
    gripper: [45, 45, 45],
    target: [80, 200, 80],
    outline: [230, 230, 230],
    table: [140, 140, 135],
    background: [25, 25, 30],
    panel: [40, 40, 46],
    paper: [250, 250, 248],
    rule: [180, 180, 180],
};

impl Palette {
    /// Every colour by its field's name, for the bindings.
    pub const fn entries(&self) -> [(&'static str, [u8; 3]); 11] {
        [
            ("upper", self.upper),
            ("bottom", self.bottom),
            ("unlabelled", self.unlabelled),
            ("gripper", self.gripper),
            ("target", self.target),
            ("outline", self.outline),
            ("table", self.table),
            ("background", self.background),
            ("panel", self.panel),
            ("paper", self.paper),
            ("rule", self.rule),
        ]
    }

    /// A colour as the renderer's shading arithmetic takes it.
    pub(crate) fn f32(c: [u8; 3]) -> [f32; 3] {
        [c[0] as f32, c[1] as f32, c[2] as f32]
    }
}
