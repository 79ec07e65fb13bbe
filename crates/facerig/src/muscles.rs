//! The 22 muscles (spec §4.2–§4.3) and the weight-increment vector they share.

use serde::{Deserialize, Serialize};

/// Which side of the face (the subject's own left/right; left is +x, §0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Side {
    /// Subject's left (+x).
    Left,
    /// Subject's right (−x).
    Right,
    /// On the midline.
    Mid,
}

macro_rules! muscles {
    ($( $id:ident = $idx:expr, $abbr:expr, $name:expr, $cps:expr, $side:ident; )*) => {
        /// One of the 22 muscles, in the fixed order used by weight vectors.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[allow(missing_docs)]
        pub enum MuscleId { $( $id = $idx ),* }

        impl MuscleId {
            /// All 22 muscles in order.
            pub const ALL: [MuscleId; 22] = [ $( MuscleId::$id ),* ];
            /// Short name (e.g. `ZM_L`).
            pub fn abbr(self) -> &'static str { match self { $( MuscleId::$id => $abbr ),* } }
            /// The paper's name.
            pub fn name(self) -> &'static str { match self { $( MuscleId::$id => $name ),* } }
            /// Number of control points (3 or 5).
            pub fn control_points(self) -> usize { match self { $( MuscleId::$id => $cps ),* } }
            /// Side of the face.
            pub fn side(self) -> Side { match self { $( MuscleId::$id => Side::$side ),* } }
        }
    };
}

muscles! {
    ZygomaticMajorL = 0, "ZM_L", "Zygomatic Major L", 3, Left;
    ZygomaticMajorR = 1, "ZM_R", "Zygomatic Major R", 3, Right;
    AngularDepressorL = 2, "AD_L", "Angular Depressor L", 3, Left;
    AngularDepressorR = 3, "AD_R", "Angular Depressor R", 3, Right;
    FrontalisInnerL = 4, "FI_L", "Frontalis Inner L", 3, Left;
    FrontalisInnerR = 5, "FI_R", "Frontalis Inner R", 3, Right;
    FrontalisMajorL = 6, "FM_L", "Frontalis Major L", 3, Left;
    FrontalisMajorR = 7, "FM_R", "Frontalis Major R", 3, Right;
    FrontalisOuterL = 8, "FO_L", "Frontalis Outer L", 3, Left;
    FrontalisOuterR = 9, "FO_R", "Frontalis Outer R", 3, Right;
    LabiNasiL = 10, "LN_L", "Labi Nasi L", 3, Left;
    LabiNasiR = 11, "LN_R", "Labi Nasi R", 3, Right;
    InnerLabiNasiL = 12, "ILN_L", "Inner Labi Nasi L", 3, Left;
    InnerLabiNasiR = 13, "ILN_R", "Inner Labi Nasi R", 3, Right;
    LateralCorrigatorL = 14, "LC_L", "Lateral Corrigator L", 3, Left;
    LateralCorrigatorR = 15, "LC_R", "Lateral Corrigator R", 3, Right;
    SecondaryFrontalisL = 16, "SF_L", "Secondary Frontalis L", 3, Left;
    SecondaryFrontalisR = 17, "SF_R", "Secondary Frontalis R", 3, Right;
    LevatorLabiiL = 18, "LL_L", "Levator Labii L", 5, Left;
    LevatorLabiiR = 19, "LL_R", "Levator Labii R", 5, Right;
    OrbicularisOris = 20, "OO", "Orbicularis Oris", 5, Mid;
    Mentalis = 21, "ME", "Mentalis", 5, Mid;
}

impl MuscleId {
    /// Index into weight vectors.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Both sides of a paired muscle given its left member (or itself if midline).
    pub fn pair(left: MuscleId) -> Vec<MuscleId> {
        match left.side() {
            Side::Mid => vec![left],
            _ => {
                let i = left.index() & !1;
                vec![MuscleId::ALL[i], MuscleId::ALL[i + 1]]
            }
        }
    }

    /// Whether this is the sphincter.
    pub fn is_sphincter(self) -> bool {
        self == MuscleId::OrbicularisOris
    }

    /// The linear muscle's contraction point: ω₀, the Mentalis' ω₄ (spec §4.3, which pushes
    /// the skin out from the insertion end); the interior ones are fat points.
    pub fn contraction_point(self) -> usize {
        if self == MuscleId::Mentalis {
            4
        } else {
            0
        }
    }
}

/// Weight increments Δω for every control point of every muscle (§0).
/// Entries beyond a muscle's control-point count are ignored and kept at 0.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MuscleWeights(pub [[f64; 5]; 22]);

impl MuscleWeights {
    /// All increments zero (the neutral face).
    pub const ZERO: MuscleWeights = MuscleWeights([[0.0; 5]; 22]);

    /// Increments of one muscle.
    pub fn get(&self, m: MuscleId) -> &[f64] {
        &self.0[m.index()][..m.control_points()]
    }

    /// Mutable increments of one muscle.
    pub fn get_mut(&mut self, m: MuscleId) -> &mut [f64] {
        &mut self.0[m.index()][..m.control_points()]
    }

    /// Set a paired muscle (both sides) or a midline one.
    pub fn set_pair(&mut self, left: MuscleId, values: &[f64]) {
        for m in MuscleId::pair(left) {
            let dst = self.get_mut(m);
            for (d, v) in dst.iter_mut().zip(values) {
                *d = *v;
            }
        }
    }

    /// self + k·other.
    pub fn add_scaled(&mut self, other: &MuscleWeights, k: f64) {
        for (a, b) in self.0.iter_mut().zip(other.0.iter()) {
            for (x, y) in a.iter_mut().zip(b.iter()) {
                *x += k * y;
            }
        }
    }

    /// k·self.
    pub fn scaled(&self, k: f64) -> MuscleWeights {
        let mut out = MuscleWeights::ZERO;
        out.add_scaled(self, k);
        out
    }

    /// Whether every increment is exactly zero.
    pub fn is_zero(&self) -> bool {
        self.0.iter().all(|m| m.iter().all(|&x| x == 0.0))
    }
}
