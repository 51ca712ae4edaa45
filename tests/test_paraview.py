"""Output that ParaView opens: the VTK series of 2D and 3D runs load with the `vtk`
package (the library ParaView is built on), velocity as a vector; the NetCDF
file loads with VTK's NetCDF-CF reader."""
import numpy as np
import pytest
import xarray as xr

from conftest import EXAMPLES
from hertzflow.simulation import run

vtk = pytest.importorskip("vtk")  # in the test extra: this skip only guards odd installs
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402

CASE = EXAMPLES / "riemann_1d.toml"
GRIDS = {
    2: ["grid.lower=[-20.0, 0.0]", "grid.upper=[10.0, 3.0]", "grid.cells=[60, 6]",
        'boundary.y_lower="wall"', 'boundary.y_upper="wall"'],
    3: ["grid.lower=[-20.0, 0.0, 0.0]", "grid.upper=[10.0, 2.0, 1.0]", "grid.cells=[30, 4, 4]",
        'boundary.y_lower="wall"', 'boundary.y_upper="wall"', 'boundary.z_lower="periodic"', 'boundary.z_upper="periodic"',
        "initial.left.velocity=[1.0, 0.5, -0.25]"],
}


@pytest.mark.parametrize("dim", [2, 3])
def test_vtk_series_of_2d_and_3d_runs(dim, tmp_path):
    ds = run(CASE, GRIDS[dim] + ["time.outputs=2", "output.vtk=true"], output=tmp_path, figures=False)
    # the .pvd lists one .vti per snapshot with its time
    import xml.etree.ElementTree as ET

    entries = list(ET.parse(tmp_path / "riemann_1d.pvd").getroot().iter("DataSet"))
    assert [float(e.get("timestep")) for e in entries] == list(ds.time.values)
    last = tmp_path / entries[-1].get("file")
    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(str(last))
    r.Update()
    img = r.GetOutput()
    assert img.GetNumberOfCells() == int(np.prod([ds.sizes[a] for a in "xyz"[:dim]]))
    cd = img.GetCellData()
    vel = cd.GetArray("velocity")
    assert vel.GetNumberOfComponents() == 3  # a vector, not three scalars
    v = vtk_to_numpy(vel)
    # VTK orders cells x fastest; the NetCDF field is (time, x, y[, z])
    ux = ds.velocity_x.isel(time=-1).values
    np.testing.assert_allclose(v[:, 0], ux.ravel(order="F"), rtol=1e-12)
    rho = vtk_to_numpy(cd.GetArray("density"))
    np.testing.assert_allclose(rho, ds.density.isel(time=-1).values.ravel(order="F"), rtol=1e-12)
    bounds = img.GetBounds()
    assert bounds[0] == pytest.approx(-20.0) and bounds[1] == pytest.approx(10.0)


def test_netcdf_loads_with_vtk_netcdf_cf_reader(tmp_path):
    run(CASE, GRIDS[2] + ["time.outputs=2"], output=tmp_path, figures=False)
    r = vtk.vtkNetCDFCFReader()
    r.SetFileName(str(tmp_path / "riemann_1d.nc"))
    r.Update()
    pd = r.GetOutput().GetPointData()
    names = {pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())}
    assert {"density", "pressure", "velocity_x", "velocity_y", "volume_fraction"} <= names
