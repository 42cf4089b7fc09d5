"""Mass-spring oscillator as an exudyn model module for cosim.fmus.exudyn_wrap (test model):
x(t) = x0 cos(sqrt(k/m) t) free, x = F/k under a constant force."""

INPUTS = {"force": 0.0}
OUTPUTS = ("position", "velocity")
PARAMETERS = {"mass": 2.0, "stiffness": 800.0, "x0": 0.1}
STEP = 1e-3
def build(mbs, parameters):
    import exudyn as exu
    from exudyn.itemInterface import (
        CoordinateSpringDamper,
        LoadCoordinate,
        MarkerNodeCoordinate,
        MassPoint,
        NodePoint,
        NodePointGround,
    )
    n = mbs.AddNode(NodePoint(referenceCoordinates=[0, 0, 0], initialCoordinates=[parameters["x0"], 0, 0]))
    mbs.AddObject(MassPoint(mass=parameters["mass"], nodeNumber=n))
    g = mbs.AddNode(NodePointGround())
    mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=g, coordinate=0))
    mx = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n, coordinate=0))
    mbs.AddObject(CoordinateSpringDamper(markerNumbers=[mg, mx], stiffness=parameters["stiffness"]))
    load = mbs.AddLoad(LoadCoordinate(markerNumber=mx, load=0.0))
    def apply(mbs, u):
        mbs.SetLoadParameter(load, "load", u["force"])
    def read(mbs):
        return {"position": mbs.GetNodeOutput(n, exu.OutputVariableType.Position)[0],
                "velocity": mbs.GetNodeOutput(n, exu.OutputVariableType.Velocity)[0]}
    return apply, read
