% From a simulated identification experiment to a plot of the identified
% paths, in Octave (the README's example; tests/test_install.sh runs it on
% the installed tree). Needs the MEX functions on the path:
%   addpath('/usr/local/lib/mrsusp/octave')
% Writes paths_octave.png into the current folder.
rec = mrsusp_simulate('protocol', 'hold', 'hold', 30, 'settle', 2, 'fs', 2000, 'seed', 1);
res = mrsusp_identify(rec, 'window_length', 25);
ok = res.valid & ~res.removed;             % well conditioned, off the road harmonics
H = squeeze(res.H(:, 1, :));               % the one output a_sf, both inputs
figure('visible', 'off');                 % no display needed
semilogy(res.f_hz(ok), abs(H(ok, :)), '.-');
xlim([0 30]);
xlabel('frequency [Hz]');
ylabel(sprintf('|H| [(%s)/%s]', res.output_units{1}, res.input_units{1}));
legend(strcat(res.outputs{1}, ' / ', res.inputs), 'interpreter', 'none', 'location', 'southeast');
title('Identified paths', 'interpreter', 'none');
print('-dpngcairo', 'paths_octave.png');
close all;                                 % (gnuplot writes the file when the figure closes)
printf('peak of |H| from %s: %.4g at %.3g Hz\n', res.inputs{1}, ...
       res.summary.max_abs_h.F_mr_fr.abs_h, res.summary.max_abs_h.F_mr_fr.f_hz);
