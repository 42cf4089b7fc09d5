"""Hand-written SSP test systems around two C FMUs (FMI 2.0 CS first-order lags, lag.c).

``lag_fmu(dest, ident, u_unit, y_unit)`` compiles ``fmu_sources/lag.c`` into an FMU;
``two_lag_ssp(dest, units=False)`` writes a folder and a .ssp archive with the system

    a: tau_a der(xa) = k_a ua - xa,  ya = xa        b: tau_b der(xb) = k_b ub - xb,  yb = xb
    a.y -> b.u     (a's y is an angle in degrees, b's u in radians; units=False: LinearTransformation factor = pi/180; units=True: a.y in deg,
                    b.u in rad, converted by the tool from the unit definitions)
    b.y -> a.u     LinearTransformation factor = -0.5, offset = 1

parameters of ``a`` from ``params.ssv`` (units=True: names mapped by ``params.ssm`` and tau given in
ms), of ``b`` inline, the DefaultExperiment with the OSP step annotation libcosim reads.
``reference(n, h, ...)`` is the exact sampled-data solution of that loop under a Jacobi master
(each lag integrated exactly with its input held), computed here with numpy.
"""
from __future__ import annotations

import math
import zipfile
from pathlib import Path
from string import Template

import numpy as np

from tests.helpers.c_fmus import SOURCES, _guid, _pack

PARAMS = {"k_a": 2.0, "tau_a": 0.5, "x0_a": 10.0, "k_b": 1.5, "tau_b": 0.2, "x0_b": 0.1}
STEP, STOP = 0.05, 2.0
DEG = math.pi / 180.0


def lag_fmu(dest: Path, ident: str, u_unit: str = "rad", y_unit: str = "rad") -> Path:
    guid = _guid()
    xml = Template((SOURCES / "lag.xml").read_text()).substitute(
        guid=guid, model_identifier=ident, u_unit=u_unit, y_unit=y_unit)
    return _pack(Path(dest), ident, "linux64", "lag.c", xml, {"GUID": f'"{guid}"'})


_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="two_lags"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="loop" description="two first-order lags in a feedback loop">
    <ssd:Elements>
      <ssd:Component name="a" source="resources/lag_a.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real$a_unit/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="params.ssv">$mapping</ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" source="resources/lag_b.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real$b_unit/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="b_values">
                <ssv:Parameters>
                  <ssv:Parameter name="k"><ssv:Real value="$k_b"/></ssv:Parameter>
                  <ssv:Parameter name="tau"><ssv:Real value="$tau_b"/></ssv:Parameter>
                  <ssv:Parameter name="x0"><ssv:Real value="$x0_b"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u">$a_to_b</ssd:Connection>
      <ssd:Connection startElement="b" startConnector="y" endElement="a" endConnector="u">
        <ssc:LinearTransformation factor="-0.5" offset="1.0"/>
      </ssd:Connection>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="deg"><ssc:BaseUnit rad="1" factor="0.017453292519943295"/></ssc:Unit>
    <ssc:Unit name="rad"><ssc:BaseUnit rad="1"/></ssc:Unit>
    <ssc:Unit name="ms"><ssc:BaseUnit s="1" factor="0.001"/></ssc:Unit>
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0.0" stopTime="$stop">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="$step"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""

_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet version="1.0" name="a_values"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssv:Parameters>
    <ssv:Parameter name="$k_name"><ssv:Real value="$k_a"/></ssv:Parameter>
    <ssv:Parameter name="tau"><ssv:Real value="$tau_value"$tau_unit/></ssv:Parameter>
    <ssv:Parameter name="x0"><ssv:Real value="$x0_a"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""

_SSM = """<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping version="1.0"
    xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon">
  <ssm:MappingEntry source="gain_half" target="k">
    <ssc:LinearTransformation factor="2.0"/>
  </ssm:MappingEntry>
</ssm:ParameterMapping>
"""


def two_lag_ssp(dest: Path, units: bool = False) -> tuple[Path, Path]:
    """(folder, archive) of the two-lag system; see the module docstring."""
    dest = Path(dest)
    folder = dest / ("two_lags_units" if units else "two_lags")
    res = folder / "resources"
    res.mkdir(parents=True, exist_ok=True)
    y_unit = "deg" if units else "rad"
    lag_fmu(dest / "build", "lag_a", y_unit=y_unit).replace(res / "lag_a.fmu")
    lag_fmu(dest / "build", "lag_b").replace(res / "lag_b.fmu")
    p = PARAMS
    ssd = Template(_SSD).substitute(
        a_unit=' unit="deg"' if units else "", b_unit=' unit="rad"' if units else "",
        a_to_b="" if units else f'<ssc:LinearTransformation factor="{DEG!r}"/>',
        mapping='<ssd:ParameterMapping source="params.ssm"/>' if units else "",
        stop=STOP, step=STEP, **{k: repr(v) for k, v in p.items()})
    (folder / "SystemStructure.ssd").write_text(ssd)
    (folder / "params.ssv").write_text(Template(_SSV).substitute(
        k_name="gain_half" if units else "k", k_a=repr(p["k_a"] / 2 if units else p["k_a"]),
        tau_value=repr(p["tau_a"] * 1000 if units else p["tau_a"]),
        tau_unit=' unit="ms"' if units else "", x0_a=repr(p["x0_a"])))
    if units:
        (folder / "params.ssm").write_text(_SSM)
    archive = dest / f"{folder.name}.ssp"
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(folder.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(folder).as_posix())
    return folder, archive


def reference(n: int = round(STOP / STEP), h: float = STEP, p: dict = PARAMS) -> np.ndarray:
    """Rows (t, ya [deg], yb [rad]) at t = 0, h, ..., n h of the loop under a Jacobi master."""
    ea, eb = math.exp(-h / p["tau_a"]), math.exp(-h / p["tau_b"])
    xa, xb = p["x0_a"], p["x0_b"]
    rows = [(0.0, xa, xb)]
    for k in range(n):
        ua, ub = -0.5 * xb + 1.0, xa * DEG  # both read the outputs at t_k (Jacobi)
        xa, xb = p["k_a"] * ua + (xa - p["k_a"] * ua) * ea, p["k_b"] * ub + (xb - p["k_b"] * ub) * eb
        rows.append(((k + 1) * h, xa, xb))
    return np.array(rows)
