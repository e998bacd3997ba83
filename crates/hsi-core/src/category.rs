//! The 40 Matterport3D `mpcat40` categories plus `void` (0) and `unlabeled` (41): the 42
//! semantic classes of PROX-E and POSA. The numeric ids are those of POSA's `mpcat40.tsv`, so
//! label grids and POSA models trained on the original data stay compatible.
//!
//! Names of imported nodes map to a category through [`Category::from_object_name`]; the
//! keyword table [`KEYWORDS`] is the single place that mapping is defined.

use serde::{Deserialize, Serialize};

macro_rules! categories {
    ($($variant:ident = $id:literal => $name:literal),* $(,)?) => {
        /// A semantic class, with the numeric id of `mpcat40.tsv`.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        #[repr(u8)]
        pub enum Category { $($variant = $id),* }

        impl Category {
            /// All 42 classes in id order.
            pub const ALL: [Category; 42] = [$(Category::$variant),*];

            /// The `mpcat40.tsv` name (`chest_of_drawers`, `tv_monitor`, ...).
            pub fn name(self) -> &'static str {
                match self { $(Category::$variant => $name),* }
            }
        }
    };
}

categories! {
    Void = 0 => "void",
    Wall = 1 => "wall",
    Floor = 2 => "floor",
    Chair = 3 => "chair",
    Door = 4 => "door",
    Table = 5 => "table",
    Picture = 6 => "picture",
    Cabinet = 7 => "cabinet",
    Cushion = 8 => "cushion",
    Window = 9 => "window",
    Sofa = 10 => "sofa",
    Bed = 11 => "bed",
    Curtain = 12 => "curtain",
    ChestOfDrawers = 13 => "chest_of_drawers",
    Plant = 14 => "plant",
    Sink = 15 => "sink",
    Stairs = 16 => "stairs",
    Ceiling = 17 => "ceiling",
    Toilet = 18 => "toilet",
    Stool = 19 => "stool",
    Towel = 20 => "towel",
    Mirror = 21 => "mirror",
    TvMonitor = 22 => "tv_monitor",
    Shower = 23 => "shower",
    Column = 24 => "column",
    Bathtub = 25 => "bathtub",
    Counter = 26 => "counter",
    Fireplace = 27 => "fireplace",
    Lighting = 28 => "lighting",
    Beam = 29 => "beam",
    Railing = 30 => "railing",
    Shelving = 31 => "shelving",
    Blinds = 32 => "blinds",
    GymEquipment = 33 => "gym_equipment",
    Seating = 34 => "seating",
    BoardPanel = 35 => "board_panel",
    Furniture = 36 => "furniture",
    Appliances = 37 => "appliances",
    Clothes = 38 => "clothes",
    Objects = 39 => "objects",
    Misc = 40 => "misc",
    Unlabeled = 41 => "unlabeled",
}

/// Keyword table for object names, checked in order; the first keyword that starts a
/// name token wins (tokens are the name split at non-letters, lower-cased; `armchair` is
/// listed before `chair`, `stool` before `chair` so `chair_stool` is a stool, and `lamp`
/// first so `lamp_table` and `table_lamp` are lighting).
///
/// The choices that are not obvious: armchairs are `chair` (mpcat40 has no armchair),
/// rugs and carpets are `floor` (people stand on them), boxes and crates are `objects`.
pub const KEYWORDS: &[(&str, Category)] = &[
    ("lamp", Category::Lighting),
    ("light", Category::Lighting),
    ("bedside", Category::ChestOfDrawers),
    ("couch", Category::Sofa),
    ("sofa", Category::Sofa),
    ("settee", Category::Sofa),
    ("daybed", Category::Bed),
    ("bed", Category::Bed),
    ("mattress", Category::Bed),
    ("stool", Category::Stool),
    ("ottoman", Category::Stool),
    ("armchair", Category::Chair),
    ("chair", Category::Chair),
    ("bench", Category::Seating),
    ("seat", Category::Seating),
    ("nightstand", Category::ChestOfDrawers),
    ("dresser", Category::ChestOfDrawers),
    ("drawer", Category::ChestOfDrawers),
    ("table", Category::Table),
    ("desk", Category::Table),
    ("cabinet", Category::Cabinet),
    ("cupboard", Category::Cabinet),
    ("wardrobe", Category::Cabinet),
    ("shelf", Category::Shelving),
    ("shelves", Category::Shelving),
    ("shelving", Category::Shelving),
    ("bookcase", Category::Shelving),
    ("pillow", Category::Cushion),
    ("cushion", Category::Cushion),
    ("picture", Category::Picture),
    ("pictureframe", Category::Picture),
    ("painting", Category::Picture),
    ("poster", Category::Picture),
    ("cactus", Category::Plant),
    ("plant", Category::Plant),
    ("flower", Category::Plant),
    ("rug", Category::Floor),
    ("carpet", Category::Floor),
    ("floor", Category::Floor),
    ("ground", Category::Floor),
    ("wall", Category::Wall),
    ("ceiling", Category::Ceiling),
    ("door", Category::Door),
    ("window", Category::Window),
    ("curtain", Category::Curtain),
    ("blind", Category::Blinds),
    ("tv", Category::TvMonitor),
    ("monitor", Category::TvMonitor),
    ("television", Category::TvMonitor),
    ("toilet", Category::Toilet),
    ("sink", Category::Sink),
    ("bathtub", Category::Bathtub),
    ("shower", Category::Shower),
    ("mirror", Category::Mirror),
    ("towel", Category::Towel),
    ("counter", Category::Counter),
    ("fireplace", Category::Fireplace),
    ("stairs", Category::Stairs),
    ("column", Category::Column),
    ("beam", Category::Beam),
    ("railing", Category::Railing),
    ("clothes", Category::Clothes),
    ("book", Category::Objects),
    ("box", Category::Objects),
    ("crate", Category::Objects),
];

impl Category {
    /// The numeric id (0..=41).
    pub fn id(self) -> u8 {
        self as u8
    }

    /// The category with this id, if any.
    pub fn from_id(id: u8) -> Option<Category> {
        Category::ALL.get(usize::from(id)).copied()
    }

    /// Parses an `mpcat40.tsv` name (case-insensitive).
    pub fn from_name(name: &str) -> Option<Category> {
        let lower = name.to_ascii_lowercase();
        Category::ALL.iter().copied().find(|c| c.name() == lower)
    }

    /// Maps an object or node name to a category with [`KEYWORDS`]; `unlabeled` if nothing
    /// matches. An exact category name (`chest_of_drawers`) matches first.
    pub fn from_object_name(name: &str) -> Category {
        if let Some(c) = Category::from_name(name) {
            return c;
        }
        let lower = name.to_ascii_lowercase();
        let tokens: Vec<&str> = lower
            .split(|c: char| !c.is_ascii_alphabetic())
            .filter(|t| !t.is_empty())
            .collect();
        for (keyword, category) in KEYWORDS {
            if tokens.iter().any(|t| t.starts_with(keyword)) {
                return *category;
            }
        }
        Category::Unlabeled
    }

    /// Whether a body can sit on objects of this class by default.
    pub fn is_seat(self) -> bool {
        matches!(
            self,
            Category::Chair | Category::Sofa | Category::Stool | Category::Seating
        )
    }

    /// An RGB colour per class for pictures and the viewer (linear, 0..1).
    pub fn colour(self) -> [f32; 3] {
        match self {
            Category::Floor => [0.62, 0.58, 0.52],
            Category::Wall => [0.85, 0.84, 0.80],
            Category::Chair => [0.80, 0.35, 0.20],
            Category::Sofa => [0.25, 0.45, 0.75],
            Category::Bed => [0.55, 0.35, 0.65],
            Category::Table => [0.55, 0.40, 0.25],
            Category::Stool => [0.90, 0.65, 0.15],
            Category::Objects => [0.35, 0.65, 0.35],
            Category::Cabinet | Category::ChestOfDrawers | Category::Shelving => [0.45, 0.30, 0.20],
            Category::Cushion => [0.85, 0.75, 0.55],
            Category::Lighting => [0.95, 0.90, 0.50],
            Category::Plant => [0.20, 0.55, 0.25],
            _ => {
                // A stable pseudo-random colour from the id.
                let h = u32::from(self.id()).wrapping_mul(2_654_435_761) >> 8;
                [
                    0.3 + 0.6 * ((h & 0xff) as f32 / 255.0),
                    0.3 + 0.6 * (((h >> 8) & 0xff) as f32 / 255.0),
                    0.3 + 0.6 * (((h >> 16) & 0xff) as f32 / 255.0),
                ]
            }
        }
    }
}

impl std::fmt::Display for Category {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_match_positions() {
        for (i, c) in Category::ALL.iter().enumerate() {
            assert_eq!(usize::from(c.id()), i);
            assert_eq!(Category::from_name(c.name()), Some(*c));
        }
        assert_eq!(Category::from_id(41), Some(Category::Unlabeled));
        assert_eq!(Category::from_id(42), None);
    }

    #[test]
    fn keyword_table_maps_common_names() {
        let cases = [
            ("couch_pillows", Category::Sofa),
            ("Sofa.001", Category::Sofa),
            ("bed_double_A", Category::Bed),
            ("chair_A_wood", Category::Chair),
            ("chair_stool", Category::Stool),
            ("armchair", Category::Chair),
            ("table_medium_long", Category::Table),
            ("Cube.037", Category::Unlabeled),
            ("chest_of_drawers", Category::ChestOfDrawers),
            ("rug_oval_A", Category::Floor),
            ("lamp_standing", Category::Lighting),
            ("lamp_table", Category::Lighting),
            ("bedside_table", Category::ChestOfDrawers),
        ];
        for (name, want) in cases {
            assert_eq!(Category::from_object_name(name), want, "{name}");
        }
    }

    #[test]
    fn serde_uses_mpcat40_names() {
        let s = serde_json::to_string(&Category::TvMonitor).unwrap();
        assert_eq!(s, "\"tv_monitor\"");
        let c: Category = serde_json::from_str("\"chest_of_drawers\"").unwrap();
        assert_eq!(c, Category::ChestOfDrawers);
    }
}
