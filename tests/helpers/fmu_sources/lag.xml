<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 2.0 Co-Simulation description of lag.c; $guid, $model_identifier and the units of u and
     y are filled in by tests/ssp_systems.py -->
<fmiModelDescription fmiVersion="2.0" modelName="Lag" guid="$guid"
    description="First-order lag tau der(x) = k u - x, y = x, integrated exactly"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="$model_identifier" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input, held over each step"><Real unit="$u_unit" start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" description="state x"><Real unit="$y_unit"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="k" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="static gain"><Real start="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="tau" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="time constant"><Real unit="s" start="1"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="x0" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="initial state"><Real unit="$y_unit" start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="5"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
