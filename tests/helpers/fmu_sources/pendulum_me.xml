<?xml version="1.0" encoding="UTF-8"?>
<!-- FMI 2.0 Model Exchange description of pendulum_me.c; $guid, $model_identifier and $directional are filled in by tests/c_fmus.py -->
<fmiModelDescription fmiVersion="2.0" modelName="PendulumME" guid="$guid"
    description="Damped pendulum driven by a torque: der(theta) = omega, der(omega) = (u - c omega - m g l sin(theta)) / (m l^2)"
    generationTool="cosim tests (hand-written C)" variableNamingConvention="structured"
    numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="$model_identifier" completedIntegratorStepNotNeeded="true"
      providesDirectionalDerivative="$directional"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="rad/s2"><BaseUnit rad="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="theta" valueReference="0" causality="output" variability="continuous" initial="exact" description="angle from hanging down"><Real unit="rad" start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="omega" valueReference="1" causality="output" variability="continuous" initial="exact" description="angular rate"><Real unit="rad/s" start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="der(theta)" valueReference="2" causality="local" variability="continuous" initial="calculated"><Real unit="rad/s" derivative="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="der(omega)" valueReference="3" causality="local" variability="continuous" initial="calculated"><Real unit="rad/s2" derivative="2"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="u" valueReference="4" causality="input" variability="continuous" description="torque at the pivot"><Real unit="N.m" start="0" min="-2" max="2"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="m" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real unit="kg" start="1"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="l" valueReference="6" causality="parameter" variability="fixed" initial="exact"><Real unit="m" start="0.5"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="c" valueReference="7" causality="parameter" variability="fixed" initial="exact"><Real unit="N.m.s/rad" start="0.1"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="g" valueReference="8" causality="parameter" variability="fixed" initial="exact"><Real unit="m/s2" start="9.81"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="3" dependencies="2"/>
      <Unknown index="4" dependencies="1 2 5"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3" dependencies="2"/>
      <Unknown index="4" dependencies="1 2 5 6 7 8 9"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
