# A sample GitHub Actions workflow: your SPH code judged by sphverify on every push.
name: sphverify
on: [push, pull_request]
jobs:
  verify:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: install sphverify (and your code's Python bindings, for the adapter)
        run: |
          pip install "sphverify @ git+https://example.org/sphverify.git"
          pip install -e .
      - name: the properties SPH claims, on your code through its adapter
        run: pytest --sph-adapter=mycode_adapter:MyCode --sph-dims=1,2 --sph-profile=ci --junitxml=properties.xml
      - name: a Sod ladder of your code's snapshots, judged against the exact solution
        run: |
          ./run_sod.sh 450 900 1800   # your code writes sod_450.hdf5, sod_900.hdf5, sod_1800.hdf5
          sphverify converge sod_450.hdf5 sod_900.hdf5 sod_1800.hdf5 --problem sod --junit converge.xml --out converge
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: sphverify-report
          path: |
            properties.xml
            converge.xml
            converge/
