<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 3.0 Co-Simulation description of ball_cs3.c; $guid and $model_identifier are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="3.0" modelName="BallCS3" instantiationToken="$guid"
    description="bouncing ball, exact parabolas; bounces in event mode when the importer uses it"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="$model_identifier" canHandleVariableCommunicationStepSize="true"
      hasEventMode="true" mightReturnEarlyFromDoStep="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="h" valueReference="1" causality="output" variability="continuous" initial="calculated" description="height, m"/>
    <Float64 name="v" valueReference="2" causality="output" variability="continuous" initial="calculated" description="velocity, m/s"/>
    <Float64 name="g" valueReference="3" causality="parameter" variability="fixed" start="9.81" description="gravity, m/s^2"/>
    <Float64 name="e" valueReference="4" causality="parameter" variability="fixed" start="0.8" description="coefficient of restitution"/>
    <Float64 name="h0" valueReference="5" causality="parameter" variability="fixed" start="1" description="initial height, m"/>
    <Float64 name="v_min" valueReference="6" causality="parameter" variability="fixed" start="0.1" description="rebound speed below which the ball rests, m/s"/>
    <Int32 name="bounces_by_importer" valueReference="7" causality="output" variability="discrete" initial="calculated" description="bounces done in event mode"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <Output valueReference="2"/>
    <Output valueReference="7"/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="7"/>
  </ModelStructure>
</fmiModelDescription>
