<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 3.0 Co-Simulation description of dahlquist.c; $guid, $model_identifier and the
     feedthrough variant's variables ($y_variable, $d_variable, $y_output, $y_initial) are filled in by
     tests/c_fmus.py -->
<fmiModelDescription fmiVersion="3.0" modelName="Dahlquist" instantiationToken="$guid"
    description="der(x) = -k x + u, integrated exactly over each step (input held)"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="$model_identifier" canHandleVariableCommunicationStepSize="true"
      hasEventMode="false" providesIntermediateUpdate="false"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" initial="calculated" description="state"/>
    <Float64 name="u" valueReference="2" causality="input" variability="continuous" start="0" description="input, held over a step"/>
    <Float64 name="k" valueReference="3" causality="parameter" variability="tunable" start="1" description="decay rate, 1/s"/>
    <Float64 name="x0" valueReference="4" causality="parameter" variability="fixed" start="1" description="initial state"/>
    <Float64 name="fail_time" valueReference="5" causality="parameter" variability="fixed" start="1e30" description="doStep returns fmi3Error from this time on, s"/>
    <Float64 name="stop_time" valueReference="8" causality="parameter" variability="fixed" start="1e30" description="doStep asks to terminate the simulation from this time on, s"/>$y_variable$d_variable
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>$y_output
    <InitialUnknown valueReference="1" dependencies="4"/>$y_initial
  </ModelStructure>
</fmiModelDescription>
