//! What a person wears, as the geometry needs it: garment types, how loose each is cut, hair
//! styles and footwear. Names are the ones records and recipes use.

/// A kind with one recorded name per variant: garments, hair styles, footwear, fabrics.
pub trait Named: Copy + Eq + 'static {
    /// Every variant, in declaration order.
    const ALL: &'static [Self];

    /// The name records and recipes use.
    fn name(self) -> &'static str;

    /// The variant called `name`, if any.
    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|k| k.name() == name)
    }
}

macro_rules! named {
    ($(#[$meta:meta])* $name:ident { $($variant:ident => $text:literal),+ $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum $name { $($variant),+ }

        impl Named for $name {
            const ALL: &'static [$name] = &[$($name::$variant),+];

            fn name(self) -> &'static str {
                match self { $($name::$variant => $text),+ }
            }
        }
    };
}

named!(
    /// Tops. Every top has sleeves of its painted length; the cut sets how far it stands off.
    TopKind {
        TShirt => "t_shirt",
        LongSleeve => "long_sleeve",
        LooseShirt => "loose_shirt",
        Jacket => "jacket",
    }
);

named!(
    /// Bottoms. A dress is a skirt whose fabric is the top's.
    BottomKind {
        Trousers => "trousers",
        Jeans => "jeans",
        Shorts => "shorts",
        Skirt => "skirt",
        Dress => "dress",
    }
);

named!(
    /// Hair styles; `Bald` has no hair geometry.
    HairStyle {
        Bald => "bald",
        Short => "short",
        Bob => "bob",
        Long => "long",
        Ponytail => "ponytail",
        Bun => "bun",
    }
);

named!(
    /// Footwear; `Barefoot` has none.
    ShoeKind {
        Barefoot => "barefoot",
        Sneakers => "sneakers",
        Boots => "boots",
    }
);

named!(
    /// What a garment is made of: it sets the pattern, roughness and cut ranges drawn for it.
    FabricKind {
        Cotton => "cotton",
        Denim => "denim",
        Knit => "knit",
        Leather => "leather",
    }
);

impl BottomKind {
    /// Skirts and dresses are surfaces around both legs, not shells of each leg.
    pub fn is_skirt(self) -> bool {
        matches!(self, BottomKind::Skirt | BottomKind::Dress)
    }
}

/// How a garment is cut, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cut {
    /// How far the garment stands off the skin at its snuggest.
    pub ease_m: f32,
    /// Extra ease reached at the hem (a loose shirt's flare, a skirt's swing).
    pub flare_m: f32,
    /// Height of the folds near the joints.
    pub fold_m: f32,
    /// The cloth's thickness, shown at the hem and at cuffs and collars.
    pub thickness_m: f32,
}

/// Hair as the geometry needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HairCut {
    pub style: HairStyle,
    /// How far the hair stands off the scalp.
    pub volume_m: f32,
    /// How far long hair falls below the neck joint (bob: about the jaw).
    pub length_m: f32,
}

/// The geometric side of one outfit; the painted `Clothing` gives where each piece sits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Garments {
    pub top: Option<(TopKind, Cut)>,
    pub bottom: Option<(BottomKind, Cut)>,
    pub hair: HairCut,
    pub shoes: ShoeKind,
    /// Height of the soles (shoes and boots).
    pub sole_m: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_unique() {
        let names: Vec<&str> = TopKind::ALL
            .iter()
            .map(|k| k.name())
            .chain(BottomKind::ALL.iter().map(|k| k.name()))
            .collect();
        for (i, name) in names.iter().enumerate() {
            assert!(!names[..i].contains(name), "{name} twice");
        }
        for &k in HairStyle::ALL {
            assert_eq!(HairStyle::from_name(k.name()), Some(k));
        }
        assert_eq!(ShoeKind::from_name("boots"), Some(ShoeKind::Boots));
        assert_eq!(ShoeKind::from_name("sandals"), None);
    }
}
