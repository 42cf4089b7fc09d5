<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 3.0 Model Exchange description of vanderpol.c; $guid and $model_identifier are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="3.0" modelName="VanDerPol" instantiationToken="$guid"
    description="Van der Pol oscillator: der(x0) = x1, der(x1) = mu (1 - x0^2) x1 - x0 + u"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="$model_identifier" needsCompletedIntegratorStep="false"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x0" valueReference="1" causality="output" variability="continuous" initial="exact" start="2"/>
    <Float64 name="der(x0)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="1"/>
    <Float64 name="x1" valueReference="3" causality="output" variability="continuous" initial="exact" start="0"/>
    <Float64 name="der(x1)" valueReference="4" causality="local" variability="continuous" initial="calculated" derivative="3"/>
    <Float64 name="mu" valueReference="5" causality="parameter" variability="tunable" start="1"/>
    <Float64 name="u" valueReference="6" causality="input" variability="continuous" start="0"/>
    <Float64 name="stop_time" valueReference="7" causality="parameter" variability="fixed" start="1e30" description="the FMU asks to terminate at this time, s"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <Output valueReference="3"/>
    <ContinuousStateDerivative valueReference="2"/>
    <ContinuousStateDerivative valueReference="4"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="4"/>
  </ModelStructure>
</fmiModelDescription>
