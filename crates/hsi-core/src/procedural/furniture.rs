//! Parametric furniture. Every piece is built in its own frame: origin at the centre of its
//! footprint on the floor, Y up, the seated (or lying) body facing +Z, backrests and
//! headboards at -Z. Parts (legs, seat, backrest, arms, cushions, pillows) are separate
//! cuboids, so the geometry has the gaps and overhangs real furniture has.
//!
//! The parameter ranges are the `*_M` constants next to each struct; [`FurnitureSpec::validate`]
//! rejects values outside them, and [`FurnitureSpec::sample`] draws inside them.

use crate::anchor::Anchor;
use crate::category::Category;
use crate::error::{HsiError, Result};
use crate::mesh::TriMesh;
use glam::Vec3;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// A closed range `(min, max)` in metres (or a plain factor where the name says so).
pub type Range = (f32, f32);

/// The geometry, anchors and category of a built piece.
#[derive(Debug, Clone, PartialEq)]
pub struct Built {
    pub mesh: TriMesh,
    pub anchors: Vec<Anchor>,
    pub category: Category,
}

/// The kinds of procedural pieces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FurnitureKind {
    Chair,
    Armchair,
    Sofa,
    LSofa,
    BedSingle,
    BedDouble,
    Table,
    LowStool,
    HighStool,
    Box,
}

impl FurnitureKind {
    pub const ALL: [FurnitureKind; 10] = [
        FurnitureKind::Chair,
        FurnitureKind::Armchair,
        FurnitureKind::Sofa,
        FurnitureKind::LSofa,
        FurnitureKind::BedSingle,
        FurnitureKind::BedDouble,
        FurnitureKind::Table,
        FurnitureKind::LowStool,
        FurnitureKind::HighStool,
        FurnitureKind::Box,
    ];

    /// The kind's name (`chair`, `l_sofa`, ...), also [`FurnitureSpec::label`]'s.
    pub fn name(self) -> &'static str {
        match self {
            FurnitureKind::Chair => "chair",
            FurnitureKind::Armchair => "armchair",
            FurnitureKind::Sofa => "sofa",
            FurnitureKind::LSofa => "l_sofa",
            FurnitureKind::BedSingle => "bed_single",
            FurnitureKind::BedDouble => "bed_double",
            FurnitureKind::Table => "table",
            FurnitureKind::LowStool => "low_stool",
            FurnitureKind::HighStool => "high_stool",
            FurnitureKind::Box => "box",
        }
    }

    /// The kind named `name` ([`FurnitureKind::name`]).
    pub fn parse(name: &str) -> Option<FurnitureKind> {
        FurnitureKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// A fully specified piece: what a scene file stores, and what [`FurnitureSpec::build`] turns
/// into a mesh with anchors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FurnitureSpec {
    Chair(ChairParams),
    Armchair(SofaParams),
    Sofa(SofaParams),
    LSofa(LSofaParams),
    Bed(BedParams),
    Table(TableParams),
    LowStool(StoolParams),
    HighStool(StoolParams),
    Box(BoxParams),
    Floor(FloorParams),
    Wall(WallParams),
}

fn draw(rng: &mut impl Rng, r: Range) -> f32 {
    // Millimetre resolution keeps scene files readable.
    (rng.random_range(r.0..=r.1) * 1000.0).round() / 1000.0
}

fn check(name: &'static str, value: f32, r: Range) -> Result<()> {
    if !value.is_finite() || value < r.0 - 1e-6 || value > r.1 + 1e-6 {
        return Err(HsiError::invalid_param(
            name,
            value,
            &format!("must lie in [{}, {}]", r.0, r.1),
        ));
    }
    Ok(())
}

fn cuboid(mesh: &mut TriMesh, min: [f32; 3], max: [f32; 3]) {
    mesh.push_cuboid(Vec3::from_array(min), Vec3::from_array(max));
}

/// Distance from the front of a backrest to the pelvis target of a seated adult.
const PELVIS_FROM_BACKREST_M: f32 = 0.15;

// ---------------------------------------------------------------------------------------
// Chair

/// A dining chair: four legs, a seat slab, two back posts and a back panel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChairParams {
    pub seat_height_m: f32,
    pub seat_width_m: f32,
    pub seat_depth_m: f32,
    pub seat_thickness_m: f32,
    pub back_height_m: f32,
    pub leg_size_m: f32,
}

impl ChairParams {
    pub const SEAT_HEIGHT_M: Range = (0.40, 0.50);
    pub const SEAT_WIDTH_M: Range = (0.40, 0.50);
    pub const SEAT_DEPTH_M: Range = (0.40, 0.48);
    pub const SEAT_THICKNESS_M: Range = (0.03, 0.06);
    /// Backrest height above the seat.
    pub const BACK_HEIGHT_M: Range = (0.35, 0.50);
    pub const LEG_SIZE_M: Range = (0.03, 0.05);
    const BACK_THICKNESS_M: f32 = 0.04;

    pub fn sample(rng: &mut impl Rng) -> Self {
        ChairParams {
            seat_height_m: draw(rng, Self::SEAT_HEIGHT_M),
            seat_width_m: draw(rng, Self::SEAT_WIDTH_M),
            seat_depth_m: draw(rng, Self::SEAT_DEPTH_M),
            seat_thickness_m: draw(rng, Self::SEAT_THICKNESS_M),
            back_height_m: draw(rng, Self::BACK_HEIGHT_M),
            leg_size_m: draw(rng, Self::LEG_SIZE_M),
        }
    }

    pub fn validate(&self) -> Result<()> {
        check("seat_height_m", self.seat_height_m, Self::SEAT_HEIGHT_M)?;
        check("seat_width_m", self.seat_width_m, Self::SEAT_WIDTH_M)?;
        check("seat_depth_m", self.seat_depth_m, Self::SEAT_DEPTH_M)?;
        check(
            "seat_thickness_m",
            self.seat_thickness_m,
            Self::SEAT_THICKNESS_M,
        )?;
        check("back_height_m", self.back_height_m, Self::BACK_HEIGHT_M)?;
        check("leg_size_m", self.leg_size_m, Self::LEG_SIZE_M)
    }

    fn build(&self) -> Built {
        let (h, w, d) = (self.seat_height_m, self.seat_width_m, self.seat_depth_m);
        let (t, l, bt) = (
            self.seat_thickness_m,
            self.leg_size_m,
            Self::BACK_THICKNESS_M,
        );
        let (hx, hz) = (w / 2.0, d / 2.0);
        let mut m = TriMesh::default();
        for (x0, z0) in [(-hx, -hz), (hx - l, -hz), (-hx, hz - l), (hx - l, hz - l)] {
            cuboid(&mut m, [x0, 0.0, z0], [x0 + l, h - t, z0 + l]);
        }
        cuboid(&mut m, [-hx, h - t, -hz], [hx, h, hz]);
        let top = h + self.back_height_m;
        cuboid(&mut m, [-hx, h, -hz], [-hx + l, top, -hz + bt]);
        cuboid(&mut m, [hx - l, h, -hz], [hx, top, -hz + bt]);
        cuboid(&mut m, [-hx + l, h + 0.15, -hz], [hx - l, top, -hz + bt]);
        let z = (-hz + bt + PELVIS_FROM_BACKREST_M).min(hz - 0.1);
        Built {
            mesh: m,
            anchors: vec![Anchor::Sit {
                pelvis: Vec3::new(0.0, h, z),
                facing: Vec3::Z,
            }],
            category: Category::Chair,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Sofa and armchair

/// An upholstered sofa (or, with one seat and the armchair ranges, an armchair): short legs,
/// a base, two arms, a backrest and one cushion per seat.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SofaParams {
    pub seats: u32,
    pub seat_width_m: f32,
    pub depth_m: f32,
    pub seat_height_m: f32,
    pub arm_width_m: f32,
    /// Arm height above the seat.
    pub arm_height_m: f32,
    pub back_thickness_m: f32,
    /// Backrest height above the seat.
    pub back_height_m: f32,
    pub leg_height_m: f32,
}

impl SofaParams {
    pub const SEATS: (u32, u32) = (2, 3);
    pub const SEAT_WIDTH_M: Range = (0.55, 0.65);
    pub const DEPTH_M: Range = (0.80, 0.95);
    pub const SEAT_HEIGHT_M: Range = (0.40, 0.48);
    pub const ARM_WIDTH_M: Range = (0.12, 0.22);
    pub const ARM_HEIGHT_M: Range = (0.15, 0.25);
    pub const BACK_THICKNESS_M: Range = (0.15, 0.25);
    pub const BACK_HEIGHT_M: Range = (0.35, 0.50);
    pub const LEG_HEIGHT_M: Range = (0.05, 0.12);
    /// Armchair: one seat, wider and with the same other ranges.
    pub const ARMCHAIR_SEAT_WIDTH_M: Range = (0.50, 0.65);
    const CUSHION_THICKNESS_M: f32 = 0.12;

    pub fn sample(rng: &mut impl Rng, armchair: bool) -> Self {
        SofaParams {
            seats: if armchair {
                1
            } else {
                rng.random_range(Self::SEATS.0..=Self::SEATS.1)
            },
            seat_width_m: draw(
                rng,
                if armchair {
                    Self::ARMCHAIR_SEAT_WIDTH_M
                } else {
                    Self::SEAT_WIDTH_M
                },
            ),
            depth_m: draw(rng, Self::DEPTH_M),
            seat_height_m: draw(rng, Self::SEAT_HEIGHT_M),
            arm_width_m: draw(rng, Self::ARM_WIDTH_M),
            arm_height_m: draw(rng, Self::ARM_HEIGHT_M),
            back_thickness_m: draw(rng, Self::BACK_THICKNESS_M),
            back_height_m: draw(rng, Self::BACK_HEIGHT_M),
            leg_height_m: draw(rng, Self::LEG_HEIGHT_M),
        }
    }

    pub fn validate(&self, armchair: bool) -> Result<()> {
        let (seats, width) = if armchair {
            ((1, 1), Self::ARMCHAIR_SEAT_WIDTH_M)
        } else {
            (Self::SEATS, Self::SEAT_WIDTH_M)
        };
        if self.seats < seats.0 || self.seats > seats.1 {
            return Err(HsiError::invalid_param(
                "seats",
                self.seats,
                &format!("must lie in [{}, {}]", seats.0, seats.1),
            ));
        }
        check("seat_width_m", self.seat_width_m, width)?;
        check("depth_m", self.depth_m, Self::DEPTH_M)?;
        check("seat_height_m", self.seat_height_m, Self::SEAT_HEIGHT_M)?;
        check("arm_width_m", self.arm_width_m, Self::ARM_WIDTH_M)?;
        check("arm_height_m", self.arm_height_m, Self::ARM_HEIGHT_M)?;
        check(
            "back_thickness_m",
            self.back_thickness_m,
            Self::BACK_THICKNESS_M,
        )?;
        check("back_height_m", self.back_height_m, Self::BACK_HEIGHT_M)?;
        check("leg_height_m", self.leg_height_m, Self::LEG_HEIGHT_M)
    }

    /// Builds the sofa; `chaise_depth_m` extends the last seat (at +X, without an arm) forward.
    fn build_with(&self, chaise_depth_m: Option<f32>) -> Built {
        let n = self.seats as f32;
        let (sw, d, h) = (self.seat_width_m, self.depth_m, self.seat_height_m);
        let (aw, bt, lh) = (self.arm_width_m, self.back_thickness_m, self.leg_height_m);
        let ct = Self::CUSHION_THICKNESS_M;
        let right_arm = chaise_depth_m.is_none();
        let width = n * sw + aw + if right_arm { aw } else { 0.0 };
        let x0 = -width / 2.0;
        let inner0 = x0 + aw;
        let inner1 = inner0 + n * sw;
        let hz = d / 2.0;
        let front_of = |seat: u32| -> f32 {
            match chaise_depth_m {
                Some(cd) if seat + 1 == self.seats => -hz + cd,
                _ => hz,
            }
        };
        let mut m = TriMesh::default();
        let far_front = front_of(self.seats - 1).max(hz);
        let x1 = x0 + width;
        for (x, z) in [
            (x0 + 0.02, -hz + 0.02),
            (x1 - 0.07, -hz + 0.02),
            (x0 + 0.02, hz - 0.07),
            (x1 - 0.07, far_front - 0.07),
        ] {
            cuboid(&mut m, [x, 0.0, z], [x + 0.05, lh, z + 0.05]);
        }
        // Base under the seats (and under the chaise).
        cuboid(&mut m, [x0, lh, -hz], [x1, h - ct, hz]);
        if let Some(cd) = chaise_depth_m {
            cuboid(&mut m, [inner1 - sw, lh, hz], [inner1, h - ct, -hz + cd]);
        }
        // Arms and back.
        cuboid(&mut m, [x0, lh, -hz], [inner0, h + self.arm_height_m, hz]);
        if right_arm {
            cuboid(&mut m, [inner1, lh, -hz], [x1, h + self.arm_height_m, hz]);
        }
        let back_x1 = if right_arm { inner1 } else { x1 };
        cuboid(
            &mut m,
            [inner0, h - ct, -hz],
            [back_x1, h + self.back_height_m, -hz + bt],
        );
        // One cushion per seat with a 1 cm seam.
        let mut anchors = Vec::new();
        let pelvis_z = -hz + bt + PELVIS_FROM_BACKREST_M;
        for s in 0..self.seats {
            let a = inner0 + s as f32 * sw + 0.005;
            let b = a + sw - 0.01;
            cuboid(&mut m, [a, h - ct, -hz + bt], [b, h, front_of(s)]);
            anchors.push(Anchor::Sit {
                pelvis: Vec3::new((a + b) / 2.0, h, pelvis_z),
                facing: Vec3::Z,
            });
        }
        // Lying: along the seats on a long sofa (head at the +X end), along a chaise.
        let inner_len = n * sw;
        if let Some(cd) = chaise_depth_m {
            let x = inner1 - sw / 2.0;
            let head = Vec3::new(x, h, -hz + bt + 0.25);
            let pelvis_z = (head.z + crate::anchor::PELVIS_TO_HEAD_M).min(-hz + cd - 0.3);
            anchors.push(Anchor::Lie {
                pelvis: Vec3::new(x, h, pelvis_z),
                head,
            });
        } else if inner_len >= 1.6 {
            let z = (-hz + bt + hz) / 2.0;
            let head = Vec3::new(inner1 - 0.25, h, z);
            anchors.push(Anchor::Lie {
                pelvis: head - Vec3::X * crate::anchor::PELVIS_TO_HEAD_M,
                head,
            });
        }
        Built {
            mesh: m,
            anchors,
            category: if self.seats == 1 {
                Category::Chair
            } else {
                Category::Sofa
            },
        }
    }
}

/// An L-shaped sofa: a sofa whose +X seat continues forward as a chaise longue.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LSofaParams {
    #[serde(flatten)]
    pub sofa: SofaParams,
    /// Depth of the chaise from the back of the sofa.
    pub chaise_depth_m: f32,
}

impl LSofaParams {
    pub const CHAISE_DEPTH_M: Range = (1.30, 1.70);

    pub fn sample(rng: &mut impl Rng) -> Self {
        LSofaParams {
            sofa: SofaParams::sample(rng, false),
            chaise_depth_m: draw(rng, Self::CHAISE_DEPTH_M),
        }
    }

    pub fn validate(&self) -> Result<()> {
        self.sofa.validate(false)?;
        check("chaise_depth_m", self.chaise_depth_m, Self::CHAISE_DEPTH_M)
    }
}

// ---------------------------------------------------------------------------------------
// Bed

/// A bed: legs, frame, mattress, a headboard at -Z and pillows at the head end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BedParams {
    pub double: bool,
    pub width_m: f32,
    pub length_m: f32,
    /// Height of the top of the mattress.
    pub mattress_top_m: f32,
    pub mattress_thickness_m: f32,
    /// Headboard height above the mattress.
    pub headboard_height_m: f32,
    pub leg_height_m: f32,
}

impl BedParams {
    pub const SINGLE_WIDTH_M: Range = (0.90, 1.00);
    pub const DOUBLE_WIDTH_M: Range = (1.40, 1.80);
    pub const LENGTH_M: Range = (1.90, 2.10);
    pub const MATTRESS_TOP_M: Range = (0.45, 0.60);
    pub const MATTRESS_THICKNESS_M: Range = (0.15, 0.25);
    pub const HEADBOARD_HEIGHT_M: Range = (0.30, 0.60);
    pub const LEG_HEIGHT_M: Range = (0.08, 0.15);
    const HEADBOARD_THICKNESS_M: f32 = 0.06;
    const PILLOW_THICKNESS_M: f32 = 0.12;

    pub fn sample(rng: &mut impl Rng, double: bool) -> Self {
        BedParams {
            double,
            width_m: draw(
                rng,
                if double {
                    Self::DOUBLE_WIDTH_M
                } else {
                    Self::SINGLE_WIDTH_M
                },
            ),
            length_m: draw(rng, Self::LENGTH_M),
            mattress_top_m: draw(rng, Self::MATTRESS_TOP_M),
            mattress_thickness_m: draw(rng, Self::MATTRESS_THICKNESS_M),
            headboard_height_m: draw(rng, Self::HEADBOARD_HEIGHT_M),
            leg_height_m: draw(rng, Self::LEG_HEIGHT_M),
        }
    }

    pub fn validate(&self) -> Result<()> {
        let width = if self.double {
            Self::DOUBLE_WIDTH_M
        } else {
            Self::SINGLE_WIDTH_M
        };
        check("width_m", self.width_m, width)?;
        check("length_m", self.length_m, Self::LENGTH_M)?;
        check("mattress_top_m", self.mattress_top_m, Self::MATTRESS_TOP_M)?;
        check(
            "mattress_thickness_m",
            self.mattress_thickness_m,
            Self::MATTRESS_THICKNESS_M,
        )?;
        check(
            "headboard_height_m",
            self.headboard_height_m,
            Self::HEADBOARD_HEIGHT_M,
        )?;
        check("leg_height_m", self.leg_height_m, Self::LEG_HEIGHT_M)?;
        if self.mattress_top_m - self.mattress_thickness_m < self.leg_height_m + 0.05 {
            return Err(HsiError::invalid_param(
                "mattress_thickness_m",
                self.mattress_thickness_m,
                "leaves no frame between the legs and the mattress",
            ));
        }
        Ok(())
    }

    fn build(&self) -> Built {
        let (w, l, top) = (self.width_m, self.length_m, self.mattress_top_m);
        let (hx, hz) = (w / 2.0, l / 2.0);
        let hb = Self::HEADBOARD_THICKNESS_M;
        let under = top - self.mattress_thickness_m;
        let lh = self.leg_height_m;
        let mut m = TriMesh::default();
        cuboid(
            &mut m,
            [-hx, 0.0, -hz],
            [hx, top + self.headboard_height_m, -hz + hb],
        );
        for (x, z) in [
            (-hx, -hz + hb),
            (hx - 0.06, -hz + hb),
            (-hx, hz - 0.06),
            (hx - 0.06, hz - 0.06),
        ] {
            cuboid(&mut m, [x, 0.0, z], [x + 0.06, lh, z + 0.06]);
        }
        cuboid(&mut m, [-hx, lh, -hz + hb], [hx, under, hz]);
        cuboid(
            &mut m,
            [-hx + 0.02, under, -hz + hb + 0.01],
            [hx - 0.02, top, hz - 0.02],
        );
        let places: Vec<f32> = if self.double {
            vec![-w / 4.0, w / 4.0]
        } else {
            vec![0.0]
        };
        let pillow_w = if self.double { w / 2.0 - 0.15 } else { 0.6 };
        let pz0 = -hz + hb + 0.06;
        let pillow_top = top + Self::PILLOW_THICKNESS_M;
        let mut anchors = Vec::new();
        for &x in &places {
            cuboid(
                &mut m,
                [x - pillow_w / 2.0, top, pz0],
                [x + pillow_w / 2.0, pillow_top, pz0 + 0.4],
            );
            let head = Vec3::new(x, pillow_top, pz0 + 0.2);
            anchors.push(Anchor::Lie {
                pelvis: Vec3::new(x, top, head.z + crate::anchor::PELVIS_TO_HEAD_M),
                head,
            });
        }
        for side in [-1.0f32, 1.0] {
            anchors.push(Anchor::Sit {
                pelvis: Vec3::new(side * (hx - 0.2), top, 0.15),
                facing: Vec3::X * side,
            });
        }
        Built {
            mesh: m,
            anchors,
            category: Category::Bed,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Table

/// A table: four legs and a top.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TableParams {
    pub height_m: f32,
    pub width_m: f32,
    pub depth_m: f32,
    pub top_thickness_m: f32,
    pub leg_size_m: f32,
}

impl TableParams {
    pub const HEIGHT_M: Range = (0.72, 0.78);
    pub const WIDTH_M: Range = (0.80, 1.80);
    pub const DEPTH_M: Range = (0.60, 0.90);
    pub const TOP_THICKNESS_M: Range = (0.03, 0.05);
    pub const LEG_SIZE_M: Range = (0.04, 0.07);

    pub fn sample(rng: &mut impl Rng) -> Self {
        TableParams {
            height_m: draw(rng, Self::HEIGHT_M),
            width_m: draw(rng, Self::WIDTH_M),
            depth_m: draw(rng, Self::DEPTH_M),
            top_thickness_m: draw(rng, Self::TOP_THICKNESS_M),
            leg_size_m: draw(rng, Self::LEG_SIZE_M),
        }
    }

    pub fn validate(&self) -> Result<()> {
        check("height_m", self.height_m, Self::HEIGHT_M)?;
        check("width_m", self.width_m, Self::WIDTH_M)?;
        check("depth_m", self.depth_m, Self::DEPTH_M)?;
        check(
            "top_thickness_m",
            self.top_thickness_m,
            Self::TOP_THICKNESS_M,
        )?;
        check("leg_size_m", self.leg_size_m, Self::LEG_SIZE_M)
    }

    fn build(&self) -> Built {
        let (hx, hz, h) = (self.width_m / 2.0, self.depth_m / 2.0, self.height_m);
        let (t, l) = (self.top_thickness_m, self.leg_size_m);
        let mut m = TriMesh::default();
        let inset = 0.04;
        for (x, z) in [
            (-hx + inset, -hz + inset),
            (hx - inset - l, -hz + inset),
            (-hx + inset, hz - inset - l),
            (hx - inset - l, hz - inset - l),
        ] {
            cuboid(&mut m, [x, 0.0, z], [x + l, h - t, z + l]);
        }
        cuboid(&mut m, [-hx, h - t, -hz], [hx, h, hz]);
        Built {
            mesh: m,
            anchors: Vec::new(),
            category: Category::Table,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Stools

/// A square stool: four legs, rungs and a top. Low and high stools share the parameters and
/// differ in their height range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StoolParams {
    pub seat_height_m: f32,
    pub top_size_m: f32,
    pub leg_size_m: f32,
}

impl StoolParams {
    pub const LOW_SEAT_HEIGHT_M: Range = (0.40, 0.50);
    pub const HIGH_SEAT_HEIGHT_M: Range = (0.65, 0.80);
    pub const TOP_SIZE_M: Range = (0.30, 0.40);
    pub const LEG_SIZE_M: Range = (0.03, 0.04);

    pub fn sample(rng: &mut impl Rng, high: bool) -> Self {
        StoolParams {
            seat_height_m: draw(
                rng,
                if high {
                    Self::HIGH_SEAT_HEIGHT_M
                } else {
                    Self::LOW_SEAT_HEIGHT_M
                },
            ),
            top_size_m: draw(rng, Self::TOP_SIZE_M),
            leg_size_m: draw(rng, Self::LEG_SIZE_M),
        }
    }

    pub fn validate(&self, high: bool) -> Result<()> {
        let range = if high {
            Self::HIGH_SEAT_HEIGHT_M
        } else {
            Self::LOW_SEAT_HEIGHT_M
        };
        check("seat_height_m", self.seat_height_m, range)?;
        check("top_size_m", self.top_size_m, Self::TOP_SIZE_M)?;
        check("leg_size_m", self.leg_size_m, Self::LEG_SIZE_M)
    }

    fn build(&self) -> Built {
        let (h, s, l) = (self.seat_height_m, self.top_size_m / 2.0, self.leg_size_m);
        let t = 0.04;
        let mut m = TriMesh::default();
        let a = s - 0.02;
        for (x, z) in [(-a, -a), (a - l, -a), (-a, a - l), (a - l, a - l)] {
            cuboid(&mut m, [x, 0.0, z], [x + l, h - t, z + l]);
        }
        // Rungs (a foot rest on high stools).
        let ry = if h > 0.6 { 0.30 } else { 0.15 };
        let r = 0.02;
        cuboid(&mut m, [-a + l, ry, -a], [a - l, ry + r, -a + r]);
        cuboid(&mut m, [-a + l, ry, a - r], [a - l, ry + r, a]);
        cuboid(&mut m, [-a, ry, -a + l], [-a + r, ry + r, a - l]);
        cuboid(&mut m, [a - r, ry, -a + l], [a, ry + r, a - l]);
        cuboid(&mut m, [-s, h - t, -s], [s, h, s]);
        Built {
            mesh: m,
            anchors: vec![Anchor::Sit {
                pelvis: Vec3::new(0.0, h, 0.0),
                facing: Vec3::Z,
            }],
            category: Category::Stool,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Box

/// A box to carry, sized as InterPhys: 0.5-1.5 times 50 x 35 x 30 cm per axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoxParams {
    pub size_m: Vec3,
}

impl BoxParams {
    pub const BASE_SIZE_M: Vec3 = Vec3::new(0.50, 0.35, 0.30);
    pub const SCALE: Range = (0.5, 1.5);

    pub fn sample(rng: &mut impl Rng) -> Self {
        let s = rng.random_range(Self::SCALE.0..=Self::SCALE.1);
        BoxParams {
            size_m: (Self::BASE_SIZE_M * s * 1000.0).round() / 1000.0,
        }
    }

    pub fn validate(&self) -> Result<()> {
        let b = Self::BASE_SIZE_M;
        let (lo, hi) = Self::SCALE;
        check("size_m.x", self.size_m.x, (b.x * lo, b.x * hi))?;
        check("size_m.y", self.size_m.y, (b.y * lo, b.y * hi))?;
        check("size_m.z", self.size_m.z, (b.z * lo, b.z * hi))
    }

    fn build(&self) -> Built {
        let h = self.size_m * 0.5;
        Built {
            mesh: TriMesh::cuboid(
                Vec3::new(-h.x, 0.0, -h.z),
                Vec3::new(h.x, self.size_m.y, h.z),
            ),
            anchors: vec![Anchor::Grab {
                center: Vec3::new(0.0, h.y, 0.0),
                size_m: self.size_m,
                grasp_height_m: h.y,
            }],
            category: Category::Objects,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Room shell

/// A floor slab whose top is at y = 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FloorParams {
    pub size_x_m: f32,
    pub size_z_m: f32,
}

/// A straight wall standing on the floor, centred on its length and thickness.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallParams {
    pub length_m: f32,
    pub height_m: f32,
    pub thickness_m: f32,
}

const ROOM_SIZE_M: Range = (1.0, 50.0);
const FLOOR_THICKNESS_M: f32 = 0.05;

impl FurnitureSpec {
    /// Draws a piece of `kind` with parameters inside the documented ranges.
    pub fn sample(kind: FurnitureKind, rng: &mut impl Rng) -> FurnitureSpec {
        match kind {
            FurnitureKind::Chair => FurnitureSpec::Chair(ChairParams::sample(rng)),
            FurnitureKind::Armchair => FurnitureSpec::Armchair(SofaParams::sample(rng, true)),
            FurnitureKind::Sofa => FurnitureSpec::Sofa(SofaParams::sample(rng, false)),
            FurnitureKind::LSofa => FurnitureSpec::LSofa(LSofaParams::sample(rng)),
            FurnitureKind::BedSingle => FurnitureSpec::Bed(BedParams::sample(rng, false)),
            FurnitureKind::BedDouble => FurnitureSpec::Bed(BedParams::sample(rng, true)),
            FurnitureKind::Table => FurnitureSpec::Table(TableParams::sample(rng)),
            FurnitureKind::LowStool => FurnitureSpec::LowStool(StoolParams::sample(rng, false)),
            FurnitureKind::HighStool => FurnitureSpec::HighStool(StoolParams::sample(rng, true)),
            FurnitureKind::Box => FurnitureSpec::Box(BoxParams::sample(rng)),
        }
    }

    /// A short name for object names (`sofa`, `bed_double`, ...).
    pub fn label(&self) -> &'static str {
        use FurnitureKind as K;
        let kind = match self {
            FurnitureSpec::Chair(_) => K::Chair,
            FurnitureSpec::Armchair(_) => K::Armchair,
            FurnitureSpec::Sofa(_) => K::Sofa,
            FurnitureSpec::LSofa(_) => K::LSofa,
            FurnitureSpec::Bed(b) if b.double => K::BedDouble,
            FurnitureSpec::Bed(_) => K::BedSingle,
            FurnitureSpec::Table(_) => K::Table,
            FurnitureSpec::LowStool(_) => K::LowStool,
            FurnitureSpec::HighStool(_) => K::HighStool,
            FurnitureSpec::Box(_) => K::Box,
            FurnitureSpec::Floor(_) => return "floor",
            FurnitureSpec::Wall(_) => return "wall",
        };
        kind.name()
    }

    /// Rejects parameters outside the documented ranges, naming the parameter.
    pub fn validate(&self) -> Result<()> {
        match self {
            FurnitureSpec::Chair(p) => p.validate(),
            FurnitureSpec::Armchair(p) => p.validate(true),
            FurnitureSpec::Sofa(p) => p.validate(false),
            FurnitureSpec::LSofa(p) => p.validate(),
            FurnitureSpec::Bed(p) => p.validate(),
            FurnitureSpec::Table(p) => p.validate(),
            FurnitureSpec::LowStool(p) => p.validate(false),
            FurnitureSpec::HighStool(p) => p.validate(true),
            FurnitureSpec::Box(p) => p.validate(),
            FurnitureSpec::Floor(p) => {
                check("size_x_m", p.size_x_m, ROOM_SIZE_M)?;
                check("size_z_m", p.size_z_m, ROOM_SIZE_M)
            }
            FurnitureSpec::Wall(p) => {
                check("length_m", p.length_m, (0.05, 50.0))?;
                check("height_m", p.height_m, (0.1, 10.0))?;
                check("thickness_m", p.thickness_m, (0.01, 1.0))
            }
        }
    }

    /// Builds the mesh and anchors after validating the parameters. Furniture is re-centred
    /// so the origin is the centre of its footprint.
    pub fn build(&self) -> Result<Built> {
        self.validate()?;
        let mut built = match self {
            FurnitureSpec::Chair(p) => p.build(),
            FurnitureSpec::Armchair(p) | FurnitureSpec::Sofa(p) => p.build_with(None),
            FurnitureSpec::LSofa(p) => p.sofa.build_with(Some(p.chaise_depth_m)),
            FurnitureSpec::Bed(p) => p.build(),
            FurnitureSpec::Table(p) => p.build(),
            FurnitureSpec::LowStool(p) | FurnitureSpec::HighStool(p) => p.build(),
            FurnitureSpec::Box(p) => p.build(),
            FurnitureSpec::Floor(p) => Built {
                mesh: TriMesh::cuboid(
                    Vec3::new(-p.size_x_m / 2.0, -FLOOR_THICKNESS_M, -p.size_z_m / 2.0),
                    Vec3::new(p.size_x_m / 2.0, 0.0, p.size_z_m / 2.0),
                ),
                anchors: Vec::new(),
                category: Category::Floor,
            },
            FurnitureSpec::Wall(p) => Built {
                mesh: TriMesh::cuboid(
                    Vec3::new(-p.length_m / 2.0, 0.0, -p.thickness_m / 2.0),
                    Vec3::new(p.length_m / 2.0, p.height_m, p.thickness_m / 2.0),
                ),
                anchors: Vec::new(),
                category: Category::Wall,
            },
        };
        let c = built.mesh.aabb().center();
        let shift = Vec3::new(-c.x, 0.0, -c.z);
        if shift != Vec3::ZERO {
            for p in &mut built.mesh.positions {
                *p += shift;
            }
            let m = glam::Mat4::from_translation(shift);
            for a in &mut built.anchors {
                *a = a.transformed(&m);
            }
        }
        Ok(built)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_kind_builds_valid_meshes_on_the_floor() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            for kind in FurnitureKind::ALL {
                let spec = FurnitureSpec::sample(kind, &mut rng);
                let built = spec.build().unwrap();
                built.mesh.validate(spec.label()).unwrap();
                let b = built.mesh.aabb();
                assert!(b.min.y.abs() < 1e-6, "{kind:?} floats: {}", b.min.y);
                assert!(b.center().x.abs() < 1e-5 && b.center().z.abs() < 1e-5);
                if kind != FurnitureKind::Box {
                    assert!(
                        built.mesh.triangle_count() > 12,
                        "{kind:?} is a single block"
                    );
                }
                for a in &built.anchors {
                    assert!(a.is_valid());
                }
            }
        }
    }

    #[test]
    fn kind_names_match_labels_and_parse_back() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for kind in FurnitureKind::ALL {
            assert_eq!(FurnitureSpec::sample(kind, &mut rng).label(), kind.name());
            assert_eq!(FurnitureKind::parse(kind.name()), Some(kind));
        }
        assert_eq!(FurnitureKind::parse("Chair"), None);
        assert_eq!(FurnitureKind::parse("floor"), None);
    }

    #[test]
    fn seat_heights_are_in_documented_ranges() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for _ in 0..100 {
            for (kind, range) in [
                (FurnitureKind::Chair, ChairParams::SEAT_HEIGHT_M),
                (FurnitureKind::Sofa, SofaParams::SEAT_HEIGHT_M),
                (FurnitureKind::Armchair, SofaParams::SEAT_HEIGHT_M),
                (FurnitureKind::HighStool, StoolParams::HIGH_SEAT_HEIGHT_M),
                (FurnitureKind::BedDouble, BedParams::MATTRESS_TOP_M),
            ] {
                let built = FurnitureSpec::sample(kind, &mut rng).build().unwrap();
                let y = built.anchors[0].point().y;
                assert!(
                    y >= range.0 - 1e-6 && y <= range.1 + 0.12 + 1e-6,
                    "{kind:?} {y}"
                );
            }
        }
    }

    #[test]
    fn out_of_range_parameters_are_rejected_by_name() {
        let mut p = ChairParams::sample(&mut rand_chacha::ChaCha8Rng::seed_from_u64(1));
        p.seat_height_m = 0.9;
        let e = FurnitureSpec::Chair(p).build().unwrap_err().to_string();
        assert!(e.contains("seat_height_m"), "{e}");
        p.seat_height_m = f32::NAN;
        assert!(FurnitureSpec::Chair(p).build().is_err());
    }

    #[test]
    fn spec_json_roundtrips() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for kind in FurnitureKind::ALL {
            let spec = FurnitureSpec::sample(kind, &mut rng);
            let json = serde_json::to_string(&spec).unwrap();
            let back: FurnitureSpec = serde_json::from_str(&json).unwrap();
            assert_eq!(spec, back, "{json}");
        }
    }
}
