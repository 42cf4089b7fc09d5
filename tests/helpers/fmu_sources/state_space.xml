<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 3.0 Model Exchange description of state_space.c; $guid and $model_identifier are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="3.0" modelName="StateSpace" instantiationToken="$guid"
    description="der(x) = A x + u, y = x; n states (structural parameter)"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="$model_identifier" needsCompletedIntegratorStep="false"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="2" min="1" max="8" description="number of states"/>
    <Float64 name="A" valueReference="2" causality="parameter" variability="fixed" start="-1 0 0 -2" description="system matrix, row-major">
      <Dimension valueReference="1"/>
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="x0" valueReference="3" causality="parameter" variability="fixed" start="1 1" description="initial state">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="x" valueReference="4" causality="output" variability="continuous" initial="calculated" description="state">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="der(x)" valueReference="5" causality="local" variability="continuous" initial="calculated" derivative="4">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="u" valueReference="6" causality="input" variability="continuous" start="0 0" description="input">
      <Dimension valueReference="1"/>
    </Float64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4"/>
    <ContinuousStateDerivative valueReference="5"/>
    <InitialUnknown valueReference="4" dependencies="3"/>
    <InitialUnknown valueReference="5" dependencies="2 3 6"/>
  </ModelStructure>
</fmiModelDescription>
