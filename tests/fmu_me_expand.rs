//! The model-description template expands to a consistent XML for every N of a build (the
//! build itself checks N = MAGPIPE_MODES in build.rs; this checks the others).

#[path = "../modelDescription/expand.rs"]
#[allow(dead_code)]
mod expand;

const TEMPLATE: &str = include_str!("../modelDescription/modelDescription.xml");

#[test]
fn template_expands_for_every_n() {
    let base = TEMPLATE.matches("<ScalarVariable").count();
    for n in 1..=expand::MAX_BUILD_MODES {
        let xml = expand::expand(TEMPLATE, n).unwrap();
        assert!(xml.contains(&format!("8c50{n:02x}}}\"")), "N = {n}: GUID");
        assert!(
            !xml.contains("@GUIDN") && !xml.contains("@MODES") && !xml.contains("\"@q\"") && !xml.contains("<!-- @"),
            "N = {n}: markers left"
        );
        assert_eq!(xml.matches("<ScalarVariable").count(), base + 4 * n);
        assert_eq!(xml.matches("derivative=\"").count(), 2 * n);
        for i in 1..=n {
            for name in [format!("q[{i}]"), format!("p[{i}]"), format!("der(q[{i}])"), format!("der(p[{i}])")] {
                assert_eq!(xml.matches(&format!("name=\"{name}\"")).count(), 1, "N = {n}: {name}");
            }
        }
        assert!(xml.contains(&format!("<Integer start=\"{n}\" min=\"1\" max=\"32\"/>")));
        // der(q[1]) is the variable after the 2N states and depends on p[1].
        let dq1 = base + 2 * n + 1;
        assert!(xml.contains(&format!("<Unknown index=\"{dq1}\" dependencies=\"{}\"/>", base + n + 1)), "N = {n}");
    }
    assert!(expand::expand(TEMPLATE, 0).is_err());
    assert!(expand::expand(TEMPLATE, expand::MAX_BUILD_MODES + 1).is_err());
    assert_eq!(expand::modes_from_env(None), Ok(3));
    assert_eq!(expand::modes_from_env(Some("6")), Ok(6));
    assert!(expand::modes_from_env(Some("six")).is_err());
}
