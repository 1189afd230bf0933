#[test]
fn cli_goldens() {
    trycmd::TestCases::new().case("../../testdata/cli/slide-segment/*.toml");
}
