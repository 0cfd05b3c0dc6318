//! The embedded font is used for all text and there is no system-font fallback.

use magsonde_plot::font::{DEJAVU_SANS, REGISTERED_FAMILIES, register_embedded_font};
use plotters::style::{FontDesc, FontFamily, FontStyle, IntoFont};

#[test]
fn the_embedded_font_is_dejavu_sans_and_ships_with_its_license() {
    assert!(
        DEJAVU_SANS.len() > 500_000,
        "full DejaVu Sans, not a subset"
    );
    // TrueType magic 0x00010000 and the family name in the name table.
    assert_eq!(&DEJAVU_SANS[..4], &[0, 1, 0, 0]);
    assert!(DEJAVU_SANS.windows(11).any(|w| w == b"DejaVu Sans"));
    let license = include_str!("../../assets/LICENSE-DejaVu.txt");
    assert!(license.contains("Bitstream Vera Fonts Copyright"));
    assert!(license.contains("Arev Fonts Copyright"));
}

#[test]
fn registered_families_measure_text_with_the_embedded_font() {
    register_embedded_font().unwrap();
    register_embedded_font().unwrap(); // idempotent
    for family in REGISTERED_FAMILIES {
        let f = FontDesc::new(FontFamily::Name(family), 20.0, FontStyle::Normal);
        let (w, h) = f.box_size("Hamburgefonstiv").unwrap();
        assert!(w > 100 && h > 10, "{family}: {w}x{h}");
        // Same metrics for every registered name: it is one font.
        let reference = ("sans-serif", 20.0)
            .into_font()
            .box_size("Hamburgefonstiv")
            .unwrap();
        assert_eq!((w, h), reference, "{family}");
    }
}

#[test]
fn an_unregistered_family_fails_instead_of_falling_back_to_a_system_font() {
    register_embedded_font().unwrap();
    // plotters is built with `ab_glyph` and without `ttf`: no font-kit, no system
    // lookup. A name that was never registered therefore has no font at all.
    let f = FontDesc::new(FontFamily::Name("DejaVu Sans"), 20.0, FontStyle::Normal);
    assert!(f.box_size("x").is_err(), "a system font was found");
    let f = FontDesc::new(
        FontFamily::Name("magsonde-no-such-font"),
        20.0,
        FontStyle::Normal,
    );
    assert!(f.box_size("x").is_err());
}
