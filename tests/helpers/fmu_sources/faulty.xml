<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 2.0 Co-Simulation description of faulty.c; $guid and $model_identifier are filled in by
     tests/faulty_fmus.py -->
<fmiModelDescription fmiVersion="2.0" modelName="Faulty" guid="$guid"
    description="der(x) = -k x + u, exact steps; misbehaves from fault_time on as fault says"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="$model_identifier" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="calculated" description="state"><Real/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="u" valueReference="1" causality="input" variability="continuous" description="input, held over a step"><Real start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="k" valueReference="2" causality="parameter" variability="tunable" description="decay rate, 1/s"><Real start="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="x0" valueReference="3" causality="parameter" variability="fixed" description="initial state"><Real start="1"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="fault_time" valueReference="4" causality="parameter" variability="fixed" description="the fault happens in the first step from this time on, s"><Real start="1e30"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="max_step" valueReference="5" causality="parameter" variability="fixed" description="longer steps are discarded, s"><Real start="1e30"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="fault" valueReference="0" causality="parameter" variability="fixed" description="0 none, 1 segmentation fault, 2 hang, 3 exit(3), 4 NaN, 5 CPU spin, 6 CPU spin ignoring SIGXCPU"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
